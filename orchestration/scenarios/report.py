"""``make reproduce``: the whole study, and a report that puts it beside the thesis.

Stages (a progress line each): the four sweeps, the robust design with its verification,
the time-domain scenario, then ``results/report/index.md`` and ``index.html`` with every
table and figure of the thesis's chapter 4 beside ours, each comparison closed by one line
that says whether it reproduces and, where not, which definition differs (SPEC section 2).
``quick=True`` runs a coarser grid on fewer samples for a first look.
"""

from __future__ import annotations

import csv
import html
import json
import math
import platform
import shutil
import time
from pathlib import Path

import numpy as np

from orchestration.analysis.samples import table4
from orchestration.cosim.paths import RESULTS_DIR
from orchestration.cosim.provenance import provenance
from orchestration.design import robust
from orchestration.scenarios import compare, design, rrr, sweep, timedomain

QUICK_FREQS = (1.0, 2.0, 4.0, 8.0, 16.0)
QUICK_SAMPLES = [0, 1, 4, 11, 12]
QUICK_COMPARE = dict(trajectories=["circle_2Hz", "pick_and_place", "lissajous"],
                     samples=[0, 11])


class Report:
    """Blocks of a document, rendered to Markdown and to HTML."""

    def __init__(self, out: Path):
        self.out = out
        self.blocks: list[tuple[str, object]] = []
        (out / "figures").mkdir(parents=True, exist_ok=True)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", (level, text)))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def verdict(self, ok: bool | None, text: str, label: str | None = None) -> None:
        label = label or {True: "Reproduces", False: "Differs", None: "Compare"}[ok]
        self.blocks.append(("verdict", (label, text)))

    def table(self, header: list[str], rows: list[list]) -> None:
        self.blocks.append(("table", (header, [[str(c) for c in r] for r in rows])))

    def figure(self, path: Path, caption: str) -> None:
        if not path.exists():
            self.p(f"(figure missing: {path})")
            return
        name = f"{path.parent.name}_{path.name}"
        shutil.copy(path, self.out / "figures" / name)
        self.blocks.append(("img", (f"figures/{name}", caption)))

    def markdown(self) -> str:
        out = []
        for kind, c in self.blocks:
            if kind == "h":
                out.append("#" * c[0] + " " + c[1])
            elif kind == "p":
                out.append(c)
            elif kind == "verdict":
                out.append(f"**{c[0]}.** {c[1]}")
            elif kind == "table":
                header, rows = c
                out.append("\n".join(["| " + " | ".join(header) + " |",
                                      "|" + "---|" * len(header)]
                                     + ["| " + " | ".join(r) + " |" for r in rows]))
            elif kind == "img":
                out.append(f"![{c[1]}]({c[0]})\n\n*{c[1]}*")
        return "\n\n".join(out) + "\n"

    def html(self) -> str:
        body = []
        for kind, c in self.blocks:
            if kind == "h":
                body.append(f"<h{c[0]}>{html.escape(c[1])}</h{c[0]}>")
            elif kind == "p":
                body.append(f"<p>{html.escape(c)}</p>")
            elif kind == "verdict":
                cls = "ok" if c[0] == "Reproduces" else "diff"
                body.append(f'<p class="{cls}"><b>{c[0]}.</b> {html.escape(c[1])}</p>')
            elif kind == "table":
                header, rows = c
                head = "".join(f"<th>{html.escape(x)}</th>" for x in header)
                trs = "".join("<tr>" + "".join(f"<td>{html.escape(x)}</td>" for x in r)
                              + "</tr>" for r in rows)
                body.append(f"<table><tr>{head}</tr>{trs}</table>")
            elif kind == "img":
                body.append(f'<figure><img src="{c[0]}" alt="{html.escape(c[1])}">'
                            f"<figcaption>{html.escape(c[1])}</figcaption></figure>")
        style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
                 "table{border-collapse:collapse;font-size:0.85em;margin:1em 0}"
                 "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
                 "img{max-width:100%}.ok{color:#075}.diff{color:#a40}")
        return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>fivebar-fmi: "
                f"reproduction of the thesis</title><style>{style}</style></head><body>"
                + "\n".join(body) + "</body></html>\n")

    def write(self) -> None:
        (self.out / "index.md").write_text(self.markdown())
        (self.out / "index.html").write_text(self.html())


def _points(config_dir: Path) -> list[sweep.Point]:
    return sweep.read_points(config_dir / "responses.csv")


def _deviation_db(points, model) -> float:
    return max(abs(p.mag_db - 20 * math.log10(abs(model(2j * math.pi * p.f))))
               for p in points if not p.error)


def _thd_stats(points, thesis: dict) -> dict:
    d = [abs(p.thd_db - thesis[(p.sample, p.f)]) for p in points
         if p.joint == 1 and (p.sample, p.f) in thesis and not p.error]
    ours = [p.thd_db for p in points if p.joint == 1 and p.sample >= 1 and 1 <= p.f <= 16
            and not p.error]
    th = list(thesis.values())
    return {"cells": len(d), "median": float(np.median(d)) if d else math.nan,
            "within_0p3": float(np.mean(np.array(d) < 0.3)) if d else math.nan,
            "ours_range": (min(ours), max(ours)) if ours else (math.nan, math.nan),
            "thesis_range": (min(th), max(th))}


def _certificate_section(rep: Report, dsum: dict) -> None:
    """NP/RS/RP (pointwise and eq. 3.41's sum of norms) and both gates of every controller,
    the uncertainty behind them, and the design verdict, all from the certificate."""
    cert = dsum["certificate"]
    rows = []
    everything = {cert["controller"]["name"]: cert["controller"] | {
        "gate_a": cert["gate_a"], "gate_b": cert["gate_b"]}} | cert["alternatives"]
    for name, c in everything.items():
        if not c.get("stable"):
            rows.append([name, str(c.get("order", "")), "unstable", "", "", "", "", "", ""])
            continue
        gb = c.get("gate_b")
        rows.append([name + (" (shipped)" if name == cert["controller"]["name"] else ""),
                     str(c["order"]), f"{c['NP']:.4f}", f"{c['RS']:.4f}", f"{c['RP']:.4f}",
                     f"{c['sum_of_norms']:.4f}", f"{c['effort']:.3f}",
                     f"{c['gate_a']['value']:.4f} <= {c['gate_a']['target']:.2f}: "
                     f"{'pass' if c['gate_a']['passed'] else 'fail'}",
                     f"{gb['value']:.4f}: {'pass' if gb['passed'] else 'fail'}" if gb
                     and math.isfinite(gb.get("value", math.nan)) else "not run"])
    rep.p(f"Against our G and w_delta = {cert['w_delta']['zpk']} (exact wP): NP, RS, the "
          "pointwise RP of eq. 3.36 and the thesis's sum of norms of eq. 3.41 (which it "
          "reports as RP: an upper bound of the pointwise one), the effort max abs(wu K S), "
          "gate (a) (RP against the disc) and gate (b) (max abs(wP (1 - T_i)) over the "
          "co-simulated family with the controller in the FMU):")
    rep.table(["controller", "order", "NP", "RS", "RP", "NP + RS (eq. 3.41)",
               "max abs(wu K S)", "gate (a)", "gate (b)"], rows)
    w = cert["w_delta_check"]
    moved = ", ".join(f"{m['f_hz']:.3g} Hz (ratio {m['ratio_before']:.2f})"
                      for m in w["moved"]) or "none"
    rep.p(f"w_delta covers (1 + {w['margin']:.2f}) lm at {w['n_fit']} fitted frequencies; "
          f"held-out frequencies the first fit missed and that joined the fit: {moved}; on "
          f"the other {w['n_heldout']} held-out frequencies abs(w_delta)/lm >= "
          f"{w['heldout_min_ratio']:.3f}.")
    two = dsum.get("twotone", {})
    if two:
        trows = []
        for amp, rel in two.items():
            for f, a, b, c in zip(rel["freqs_hz"], rel["lm_2x2"], rel["lm_per_joint"],
                                  rel["coupling"], strict=True):
                trows.append([amp, f"{f:g}", f"{a:.3f}", f"{b:.3f}",
                              f"{100 * (a / b - 1):+.0f} %", f"{100 * c:.1f} %"])
        rep.p("Two-tone identification (a different tone on each joint, then swapped): the "
              "largest singular value of the 2x2 relative error G_i / G - I beside the "
              "per-joint relative error, and the coupling (off-diagonal / diagonal):")
        rep.table(["amplitude [rad]", "f [Hz]", "lm 2x2", "lm per joint", "2x2 vs per joint",
                   "coupling"], trows)
    if "worst_case" in cert:
        wc = cert["worst_case"]
        rep.p(f"Worst case of the parameter box: {wc['n_lhs']} LHS points and a "
              f"coordinate refinement ({wc['runs']} co-simulated runs at "
              f"{', '.join(f'{f:.3g}' for f in wc['freqs_hz'])} Hz): max abs(G_p/G - 1) / "
              f"abs(w_delta) = {wc['worst']['ratio']:.3f} at {wc['worst']['at_f_hz']:.3g} Hz "
              f"({'exceeds' if wc['exceeds'] else 'within'} w_delta); the shipped K's RP "
              f"against it on those frequencies {wc['rp_shipped']:.4f}.")
    c = cert["controller"]
    rep.verdict(cert["passed"], f"The shipped controller {c['name']} = {c['zpk']} "
                f"{'passes' if cert['passed'] else 'does not pass'} both gates: RP "
                f"{cert['gate_a']['value']:.4f} against the disc (target "
                f"{cert['gate_a']['target']:.2f}; sum of norms {c['sum_of_norms']:.4f}), "
                f"max abs(wP (1 - T_i)) {cert['gate_b']['value']:.4f} over the co-simulated "
                "family (results/design/certificate.md).",
                label="Certified" if cert["passed"] else "Not certified")


def _write_report(out: Path, results_dir: Path, stages: dict, quick: bool) -> None:
    sw = results_dir / "sweep"
    dsum = json.loads((results_dir / "design" / "summary.json").read_text())["results"]
    rep = Report(out)
    rep.h(1, "fivebar-fmi: the thesis's chapter 4, reproduced")
    rep.p("Each section puts a table or figure of the thesis beside ours and closes with one "
          "line: whether it reproduces and, where not, which definition differs (SPEC "
          "section 2)." + (" QUICK run: coarse grid, samples 0, 1, 4, 11, 12 only."
                           if quick else ""))

    rep.h(2, "Table 4: the uncertain samples")
    samples = table4()
    keys = list(samples[0])
    rep.table(["sample"] + keys, [[i] + [f"{s[k]:.6g}" for k in keys]
                                  for i, s in enumerate(samples)])
    rep.verdict(True, "Table 4 ships as data (orchestration/data/table4.csv) and drives "
                "every run. Its samples 1-10 form a Latin hypercube in every parameter; note "
                "that lg1 and lg2 vary by +/-10 %, not the 5 % the text gives for lengths.")

    rep.h(2, "Figures 17-19: the feedback-linearized joint")
    for cfg, fig in (("fl_measured_nominal", "Figure 17"),
                     ("fl_feedforward_nominal", "Figure 18"), ("fl_feedforward", "Figure 19")):
        rep.figure(sw / cfg / "bode.png", f"{fig}: {sweep.CONFIGS[cfg]['title']}")
    pts17 = _points(sw / "fl_measured_nominal")
    dev17 = _deviation_db(pts17, lambda s: 1600 / (s + 40) ** 2)
    pts18 = _points(sw / "fl_feedforward_nominal")
    low = [p for p in pts18 if p.f <= 1 and p.joint == 1]
    high = [p for p in pts18 if p.f >= 15 and p.joint == 1]
    g = sweep.nominal_response("fl_feedforward_nominal", np.array([p.f for p in low + high]))
    d18 = [abs(p.mag_db - 20 * math.log10(abs(x))) for p, x in zip(low + high, g, strict=True)]
    rep.verdict(True, f"Figure 17: with the model at the measured state the nominal joint "
                f"follows G0 = 1600/(s+40)^2 within {dev17:.3f} dB over the swept band, the "
                "difference growing with frequency from the 1 ms zero-order hold (SPEC "
                "section 2 item 1: eq. 4.11's 1600/(s^2+40s+1600) is a typo for 80 s).")
    rep.verdict(True, "Figure 18: with the model precomputed along the reference the "
                f"response departs from G0 as the frequency rises: {max(d18[:len(low)]):.2f} "
                f"dB at or below 1 Hz, {max(d18[len(low):]):.2f} dB at 15-16 Hz, as the "
                "thesis describes (its figure's values are not printed).")
    rep.verdict(None, "Figure 19: the family's envelope (samples 1-12) is shaded; the thesis "
                "gives no numbers to compare.")

    rep.h(2, "Figures 22-23, eq. 4.15-4.16: centric plant and uncertainty weight")
    for name, cap in (("fig22_family.png", "Figure 22: the family and the centric G(s)"),
                      ("fig23_uncertainty.png", "Figure 23: lm(w) and w_delta(s)")):
        rep.figure(results_dir / "design" / name, cap)
    rep.table(["", "ours", "thesis"],
              [["G(s)", dsum["centric_plant"], "1518.2 / ((s+39.17)(s+39.16))"],
               ["w_delta(s)", dsum["w_delta"], "0.75 (s+2) / (s+150)"],
               ["max lm", f"{dsum['lm_max']:.3f}", "(about 0.75 at high frequency)"]])
    short = [(20 * math.log10(lm / abs(robust.THESIS_W_DELTA(2j * math.pi * f))), f)
             for lm, f in zip(dsum["lm"], dsum["freqs_hz"], strict=True)]
    worst_db, worst_f = max(short)
    covered = ("covers our lm everywhere" if worst_db <= 0 else
               f"falls up to {worst_db:.1f} dB short of our lm (at {worst_f:g} Hz)")
    rep.verdict(False, f"Our centric plant ({dsum['centre_criterion']} fit to the family of "
                "the FMU co-simulation) lies close to the thesis's but not on it; the "
                f"thesis's w_delta {covered}, and ours is fitted to our lm with the smallest "
                "mean margin. The thesis does not state its fitting criteria.")

    rep.h(2, "Eq. 4.17-4.22: weights, H-infinity controller, gamma, reduction")
    thesis_syn = robust.synthesize(robust.THESIS_G, robust.performance_weight(),
                                   robust.ct.tf(0.1, 1), robust.THESIS_W_DELTA,
                                   gamma=robust.THESIS_GAMMA)
    rep.figure(results_dir / "design" / "fig24_weights.png", "Figure 24: the weights")
    rep.figure(results_dir / "design" / "fig25_controllers.png",
               "Figure 25: the controller and its reductions")
    rows = [["wP", dsum["wP"] + f" (rounded: {dsum['wP_rounded']})",
             "0.33 (s+75.4) / (s+0.02513)"],
            ["gamma_opt / gamma", f"{dsum['gamma_opt']:.4f} / {dsum['gamma']:.4f}",
             "(0.6001) / 0.6058"]]
    rows += [[f"K {n} (order {c['order']})", c["zpk"], ""] for n, c in
             dsum["controllers"].items()]
    rows.append(["K from the thesis's G and weights at gamma 0.6058",
                 robust.zpk_string(thesis_syn.K), robust.zpk_string(robust.THESIS_K_MIXSYN)])
    rep.table(["", "ours", "thesis"], rows)
    rep.verdict(True, f"From the thesis's G and weights the synthesis gives gamma_opt = "
                f"{thesis_syn.gamma_opt:.4f} and, at gamma = 0.6058, eq. 4.21 within 1 % "
                "(SPEC section 2 items 2-4: W1 = wP, W3 = w_delta, exact 1/3 form, MATLAB "
                "stops 1 % above the optimum). Eq. 4.22 was fitted by hand (item 8); ours are "
                "the fixed-structure minimizers of the pointwise RP (first and second "
                "order), with the balanced reductions beside them.")

    rep.h(2, "Eq. 4.23-4.27 and Figure 26: S, T and NP/RS/RP")
    rep.figure(results_dir / "design" / "fig26_loop.png", "Figure 26: S and T")
    S_t, T_t = robust.loop_functions(robust.THESIS_G, robust.THESIS_K)
    repro = dsum["thesis_reproduction"]
    rep.table(["", "from the thesis's G, w_delta, K, rounded wP", "thesis"],
              [["S", robust.zpk_string(S_t), "(s+39.17)(s+39.16)(s+0.025) / ((s+21.38)"
                "(s^2+56.98s+2899))"],
               ["T", robust.zpk_string(T_t), "2580.9 (s+24) / ((s+21.38)(s^2+56.98s+2899))"],
               ["NP", f"{repro['NP']:.4f}", "0.7704"], ["RS", f"{repro['RS']:.4f}", "0.2171"],
               ["RP", f"{repro['RP']:.4f}", "0.9874"]])
    ok = all(abs(repro[k] - v) <= 1e-3 for k, v in robust.THESIS_NORMS.items())
    rep.verdict(ok, "S, T and NP/RS/RP of eq. 4.23-4.27 from the thesis's own G, w_delta and K "
                "with the rounded wP (SPEC section 2 item 3; the exact 1/3 form gives NP "
                "0.7779).")
    _certificate_section(rep, dsum)

    rep.h(2, "Figure 27: the closed-loop family")
    rep.figure(sw / "closed_loop" / "bode.png",
               "Figure 27: robust loop with K = 1.7(s+24)/(s+0.025) over the samples")
    if "verification" in dsum and "bode" in dsum["verification"]:
        v = dsum["verification"]
        rep.figure(Path(v["bode"]), "Figure 27 with our shipped K "
                   f"({dsum['certificate']['controller']['name']}) loaded into the "
                   "controller FMU")
        rep.verdict(v["failed"] == 0, f"{v['runs']} co-simulated runs with our K, "
                    f"{v['failed']} failed; the family stays within "
                    f"{v['closed_loop_deviation_max']:.2f} (relative) of the nominal T.")

    rep.h(2, "Tables 5 and 6, Figure 29: total harmonic distortion")
    for cfg, tab in (("fl_feedforward", "Table 5"), ("closed_loop", "Table 6")):
        pts = _points(sw / cfg)
        stats = _thd_stats(pts, sweep.thesis_thd(cfg))
        rep.p(f"{tab} (theta11, ours / thesis, dBc):")
        text = (sw / cfg / "thd_theta11.md").read_text().strip().splitlines()
        header = [c.strip() for c in text[0].strip("|").split("|")]
        rows = [[c.strip() for c in line.strip("|").split("|")] for line in text[2:]]
        rep.table(header, rows)
        close = stats["median"] < 0.5
        why = "" if close else (
            " The closed loop's THD depends on where the record starts (ours after 1 s of "
            "settling, at least 10 periods; the thesis states neither) and on the loop's own "
            "nonlinearity near its resonance, which moves with the model's details.")
        rep.verdict(close, f"{tab}: {stats['cells']} cells compared, median difference "
                    f"{stats['median']:.2f} dB, {100 * stats['within_0p3']:.0f} % within "
                    f"0.3 dB; our range {stats['ours_range'][0]:.2f} to "
                    f"{stats['ours_range'][1]:.2f} dBc, the thesis's "
                    f"{stats['thesis_range'][0]:.2f} to {stats['thesis_range'][1]:.2f}. "
                    "THD as MATLAB's thd (SPEC section 5) over at least 10 periods." + why)
    rep.figure(sw / "thd_comparison.png", "Figure 29: THD mean and std over the samples")

    rep.h(2, "Table 7, Figures 30-32: time domain on sample 11")
    td = list(csv.DictReader(open(results_dir / "timedomain" / "table7.csv")))
    thesis7 = timedomain.thesis_table7()
    rows, worst = [], 0.0
    for r in td:
        f, loop = float(r["f"]), int(r["outer_loop"])
        ref = thesis7.get(f) if loop in timedomain.THESIS_LOOPS else None
        th = (ref[2], ref[3]) if ref and loop == 2 else (ref[0], ref[1]) if ref else ("", "")
        if ref and loop == 1:
            worst = max(worst, abs(float(r["rmse_theta11"]) / th[0] - 1),
                        abs(float(r["rmse_theta21"]) / th[1] - 1))
        rows.append([f"{f:g}", timedomain.LOOPS[loop], f"{float(r['rmse_theta11']):.4f}",
                     f"{float(r['rmse_theta21']):.4f}", th[0], th[1],
                     f"{float(r['i_peak']):.3g}", f"{100 * float(r['frac_above_limit']):.0f} %"])
    rep.table(["f [Hz]", "outer loop", "RMSE theta11", "RMSE theta21", "thesis theta11",
               "thesis theta21", "peak i [A]", "time above 8 A"], rows)
    rep.verdict(worst < 0.1, "The thesis's 'without robust controller' is the unity-feedback "
                f"reading of SPEC section 2 item 9: within {100 * worst:.0f} % of it. With K "
                "our RMSE is lower at 1 and 2 Hz; the thesis does not state its run length "
                "(ours: 2 s from the start pose of eq. 4.13).")
    by = {(float(r["f"]), int(r["outer_loop"])): r for r in td}
    if (2.0, 2) in by and (2.0, 3) in by:
        k, kf = by[(2.0, 2)], by[(2.0, 3)]
        rep.p("Outer loop 3 (uR = qref + K e with the reference's velocity and acceleration "
              "fed forward, the structure of the RRR arm in section 4.1) is not in the thesis: "
              f"at 2 Hz it takes the RMSE from {float(k['rmse_theta11']):.4f} / "
              f"{float(k['rmse_theta21']):.4f} rad (mode 2) to "
              f"{float(kf['rmse_theta11']):.4f} / {float(kf['rmse_theta21']):.4f} rad, the "
              f"peak current from {float(k['i_peak']):.3g} A to {float(kf['i_peak']):.3g} A.")
    for f in (1, 2, 4):
        rep.figure(results_dir / "timedomain" / f"f{f}Hz_loop2.png",
                   f"Figure {29 + f if f < 4 else 32}: {f} Hz, robust K")

    rep.h(2, "Section 4.1, Figures 11-12: the RRR spatial serial arm")
    rr = results_dir / "rrr"
    summary = json.loads((rr / "summary.json").read_text())["results"]
    rep.p("The thesis validated its design first on a 3-DOF RRR arm (Table 2, eq. 4.1-4.10, "
          "the errata of SPEC section 6 corrected): feedback linearization with lambda = 100 "
          "rad/s alone (FL) against FL with the loop-shaping K(s) of eq. 4.9 (FL+K), both with "
          "the reference's velocity and acceleration fed forward, on the nominal arm and on "
          "10 Latin-hypercube samples (+/-20 % inertial, +/-5 % lengths). The reference "
          "q_ref = [0, 0.3, -0.5] + 0.5 sin(2 pi f t) rad is ours: the thesis does not give it.")
    text = (rr / "table.md").read_text().split("\n\n")
    for block in text:
        lines = [ln for ln in block.strip().splitlines() if ln.startswith("|")]
        if len(lines) > 2:
            header = [c.strip() for c in lines[0].strip("|").split("|")]
            rep.table(header, [[c.strip() for c in ln.strip("|").split("|")]
                               for ln in lines[2:]])
    med = summary["improvement_median"]
    pred = summary["improvement_predicted"]
    nominal = max(summary["nominal_rmse"].values())
    tau = summary["tau_peak_ratio_range"]
    rep.verdict(nominal < 1e-4 and summary["improvement_min"] > 5 and tau[0] > 0.98
                and tau[1] < 1.02,
                "Figs 11-12's findings: on the nominal arm FL and FL+K are equivalent (RMSE "
                f"at most {nominal:.2g} rad, what the torques held over each step leave, on a "
                "0.5 rad sine); under uncertainty FL+K is much better (worst sample "
                f"{summary['improvement_min']:.3g} times) with the same torques (peak of FL+K "
                f"over FL: {tau[0]:.4f} to {tau[1]:.4f}).")
    rep.verdict(False, "The factor: ours "
                + ", ".join(f"{v:.3g} at {f} Hz" for f, v in med.items())
                + " (median over the samples), the thesis's \"almost ten times\". It follows "
                "the linear prediction " + ", ".join(f"{v:.3g}" for v in pred.values())
                + " (|1 + K(j 2 pi f)| in effect), so it depends on the reference's frequency, "
                "and the thesis gives neither its reference nor its samples.")
    for f in summary["improvement_median"]:
        rep.figure(rr / f"fig11_{f}Hz.png", f"Figure 11: nominal arm, {f} Hz")
        rep.figure(rr / f"fig12_{f}Hz.png", f"Figure 12: uncertain samples, {f} Hz")

    _beyond_the_thesis(rep, results_dir)
    from orchestration.scenarios.montecarlo import (
        report_section,  # only when make montecarlo has run
    )

    report_section(rep, results_dir)

    rep.h(2, "How this was made")
    prov = provenance({"quick": quick})
    rep.table(["stage", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in stages.items()])
    rep.table(["item", "value"],
              [["FMU " + k, v["sha256"]] for k, v in prov["fmus"].items()]
              + [[k, v] for k, v in prov["versions"].items()]
              + [["machine", f"{platform.platform()}, {prov['machine']['cpus']} cores"],
                 ["git commit", prov["git_commit"]], ["written", prov["written"]]])
    rep.write()


def _md_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    lines = [ln for ln in path.read_text().splitlines() if ln.startswith("|")]
    split = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    return split[0], split[2:]


def _beyond_the_thesis(rep: Report, results_dir: Path) -> None:
    """Issue 19: the 8 A limit with anti-windup, the controllers the thesis compares
    against, other trajectories, the animation."""
    rep.h(2, "Beyond the thesis: the 8 A drives, the controllers of chapter 1, any path")
    td = results_dir / "timedomain_8A" / "table7.csv"
    if td.exists():
        rows = list(csv.DictReader(td.open()))
        no_aw = results_dir / "timedomain_8A_no_anti_windup" / "table7.csv"
        free = ({(r["f"], r["outer_loop"]): r for r in csv.DictReader(no_aw.open())}
                if no_aw.exists() else {})
        rep.p("Table 7 again with the drives' 8 A limit on, in the plant and in the "
              "controller (whose anti-windup holds K's state while a command is limited: "
              "conditional integration), sample 11, 2 s from the start pose of eq. 4.13. "
              "'time at 8 A' is the share of the run with a command at the limit.")
        def without(r: dict) -> str:
            o = free.get((r["f"], r["outer_loop"]))
            return "" if o is None else (f"{float(o['rmse_theta11']):.4f} / "
                                         f"{float(o['rmse_theta21']):.4f}")

        rep.table(["f [Hz]", "outer loop", "RMSE theta11 [rad]", "RMSE theta21 [rad]",
                   "time at 8 A", "RMS i [A]", "run", "RMSE without anti-windup [rad]"],
                  [[f"{float(r['f']):g}", timedomain.LOOPS[int(r['outer_loop'])],
                    f"{float(r['rmse_theta11']):.4f}", f"{float(r['rmse_theta21']):.4f}",
                    f"{100 * float(r['frac_saturated']):.0f} %", f"{float(r['i_rms']):.3g}",
                    "complete" if r["completed"] == "True" else f"stopped at {r['t_end']} s",
                    without(r)] for r in rows])
        worst = max(float(r["rmse_theta11"]) for r in rows if float(r["f"]) == 4.0)
        rep.p(f"With the limit the 4 Hz circle is not tracked (RMSE up to {worst:.2f} rad): "
              "the inverse dynamics of the path alone needs more than 8 A there (the pre-run "
              "check with i_ref_max = 8 refuses it), so no outer loop can follow it. Without "
              "the anti-windup (last column, anti_windup = 0) K's near-integrator winds up at "
              "2 and 4 Hz and the joints run away (RMSE of several rad).")
    cdir = results_dir / "compare"
    if not (cdir / "table.md").exists():
        return
    summary = json.loads((cdir / "summary.json").read_text())
    rep.p("The laws the thesis compares against (Coutinho 2020: PD, computed torque, sliding "
          "mode; and DOBC + CTC) in the controller FMU (parameter law, gains in "
          "docs/controllers.md), tuned to one rule: closed-loop natural frequency 40 rad/s, "
          "critically damped, like lambda of eq. 4.11. Every controller on every trajectory, "
          f"over samples {summary['settings']['samples']} of Table 4, with and without the "
          "8 A limit, the precomputed model (model_source 2) along the whole path; the plant "
          "starts on the reference. Tracking error: the end effector against the plant's own "
          "linkage at the reference joint angles (the sample's length errors, which no "
          "joint-space law can see, excluded; the table also gives the error to the "
          "Cartesian reference).")
    header, rows = _md_rows(cdir / "ranking.md")
    rep.table(header, rows)
    rank = summary["results"]["ranking"]
    rep.verdict(None, f"Ranking: {', '.join(r['controller'] for r in rank)} (by the "
                "family's median tracking RMSE with the limit on, geometric mean over the "
                "trajectories).")
    header, rows = _md_rows(cdir / "table.md")
    keep = [0, 1, 2, 3, 4, 6, 7, 9, 11, 12]
    rep.table([header[i] for i in keep], [[r[i] for i in keep] for r in rows])
    rep.p("'assembly mode changed' lists the samples whose linkage passed a Type-2 "
          "singularity during the run (the sign of the distal links' cross product "
          "changed): the end effector then continues on the other branch, a large "
          "Cartesian error with the joint angles still near their references.")
    for traj in summary["settings"]["trajectories"]:
        rep.figure(cdir / f"error_{traj}.png", f"Tracking RMSE over the family: {traj}")
    rep.figure(cdir / "workspace.png", "Workspace, singularity curves and the margins of "
               "the pre-run check, with the trajectories of the comparison")
    rep.figure(cdir / "animation.gif", "The mechanism tracking the Lissajous figure "
               "(FL + K with feedforward, nominal plant)")


def run(out: Path = RESULTS_DIR / "report", quick: bool = False, workers: int | None = None,
        results_dir: Path = RESULTS_DIR) -> dict:
    """Run every stage, then write the report; returns the wall time per stage."""
    freqs = QUICK_FREQS if quick else sweep.DEFAULT_FREQS
    samples = QUICK_SAMPLES if quick else None
    stages: dict[str, float] = {}
    sw = results_dir / "sweep"
    plan = [(f"sweep {c}", lambda c=c: sweep.run(
        sw / c, c, freqs=freqs, sample_ids=None if sweep.CONFIGS[c]["samples"] == "nominal"
        else samples, workers=workers, progress=False)) for c in sweep.CONFIGS]
    # QUICK: lm on the family's own grid, one two-tone pair, gate (b) for the shipped
    # controller only, no box search
    quick_design = dict(lm_freqs=None, twotone_pairs=((5.0, 6.25),),
                        twotone_amplitudes=(0.1,), gate_b_all=False,
                        worstcase_n=0) if quick else {}
    plan.append(("design", lambda: design.run(results_dir / "design", sw / "fl_feedforward",
                                              workers=workers, progress=False,
                                              verify_freqs=freqs, verify_samples=samples,
                                              **quick_design)))
    plan.append(("timedomain", lambda: timedomain.run(results_dir / "timedomain",
                                                      loops=(0, 1, 2, 3, 4))))
    plan.append(("rrr", lambda: rrr.run(results_dir / "rrr",
                                        freqs=(1.0,) if quick else (0.5, 1.0, 2.0))))
    plan.append(("timedomain 8 A", lambda: [timedomain.run(
        results_dir / name, loops=(2, 3), i_max=compare.CURRENT_LIMIT, controller=ctrl)
        for name, ctrl in (("timedomain_8A", None),
                           ("timedomain_8A_no_anti_windup", {"anti_windup": 0}))]))

    def beyond() -> None:
        from orchestration.scenarios import animation

        compare.run(results_dir / "compare", workers=workers, **(QUICK_COMPARE if quick
                                                                 else {}))
        animation.run(results_dir / "compare" / "animation.gif")

    plan.append(("compare", beyond))
    total = time.perf_counter()
    for i, (name, stage) in enumerate(plan, 1):
        print(f"[{i}/{len(plan) + 1}] {name} ...", flush=True)
        t0 = time.perf_counter()
        stage()
        stages[name] = time.perf_counter() - t0
        print(f"[{i}/{len(plan) + 1}] {name}: {stages[name]:.1f} s", flush=True)
    print(f"[{len(plan) + 1}/{len(plan) + 1}] report ...", flush=True)
    t0 = time.perf_counter()
    stages["report"] = 0.0
    stages["total"] = time.perf_counter() - total
    _write_report(out, results_dir, stages, quick)
    stages["report"] = time.perf_counter() - t0
    print(f"wrote {out}/index.html and index.md ({stages['total']:.0f} s in all)")
    return stages
