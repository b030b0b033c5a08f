"""``make design``: the robust design of thesis section 4.4, from the swept family to a
controller loaded into the controller FMU.

1. The family: the complex responses of the feedback-linearized joints (model matrices
   precomputed, ``sweep --config fl_feedforward``) of samples 1-12, both joints.
2. The centric nominal plant G(s) (eq. 4.15), the worst-case multiplicative uncertainty
   lm(w) (eq. 3.15) and its rational bound w_delta(s) (eq. 3.16): ``orchestration.design.fitting``.
   The default criterion of the centric fit is ``relative-minimax``: the smallest worst
   factor by which lm exceeds, at any swept frequency, the least uncertainty any model could
   have there; it puts G at the centre of the family frequency by frequency, as the
   thesis's Fig. 22 asks.  ``log-ls`` (least squares in the complex log against the
   family's Chebyshev centre) is close to it; plain ``minimax`` (the smallest worst-case lm
   over the band) flattens lm to 0.40 at every frequency on this family, trading the
   low-frequency accuracy that performance needs for the spread at 15 Hz.  The bound
   w_delta is capped at ``wdelta_hf_max`` (default 1: 100 % uncertainty) above the band:
   lm is still rising at 16 Hz, and without the cap the fit's pole runs to its bound.
3. The weights wP (eq. 3.14) and wu, the mixed-sensitivity synthesis at gamma_opt (1 + tol),
   the order reductions, NP/RS/RP (eq. 3.39-3.41): ``orchestration.design.robust``.
4. ``controller.json``: the K.b, K.a parameters of the chosen controller for the FMU, and
   its verification: the co-simulated closed-loop family (Fig. 27) and a time-domain run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import control as ct
import numpy as np

from orchestration.cosim.paths import RESULTS_DIR
from orchestration.cosim.provenance import write_summary
from orchestration.design import robust
from orchestration.design.fitting import (
    fit_centric_plant,
    fit_uncertainty_weight,
    worst_case_uncertainty,
)
from orchestration.scenarios import sweep, timedomain

FAMILY_CONFIG = "fl_feedforward"


def load_family(sweep_dir: Path, workers: int | None = None, progress: bool = True):
    """(freqs [Hz], responses[members, freqs]) of samples >= 1, both joints; runs the sweep
    if its results are missing."""
    path = sweep_dir / "responses.csv"
    if not path.exists():
        print(f"design: {path} is missing, running the {FAMILY_CONFIG} sweep first")
        sweep.run(sweep_dir, FAMILY_CONFIG, workers=workers, progress=progress)
    points = [p for p in sweep.read_points(path) if p.sample >= 1 and not p.error]
    freqs = np.array(sorted({p.f for p in points}))
    members = sorted({(p.sample, p.joint) for p in points})
    if len(members) < 2 or len(freqs) < 3:
        raise ValueError(f"{path}: need at least 2 members and 3 frequencies for a design")
    index = {(p.sample, p.joint, p.f): complex(p.re, p.im) for p in points}
    try:
        resp = np.array([[index[(s, j, f)] for f in freqs] for s, j in members])
    except KeyError as e:
        raise ValueError(f"{path}: the sweep has no point {e.args[0]}") from None
    return freqs, resp


def _bode(ax_mag, ax_ph, sys, w, **kw):
    g = sys(1j * w)
    ax_mag.semilogx(w / (2 * np.pi), 20 * np.log10(np.abs(g)), **kw)
    if ax_ph is not None:
        ax_ph.semilogx(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(g))), **kw)


def _figures(out: Path, freqs, resp, G, lm, wdelta, wP, wu, controllers, fmu_name, S, T):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-2, 4, 600)
    # Fig. 22: the family and the centric plant.
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for r in resp:
        ax[0].semilogx(freqs, 20 * np.log10(np.abs(r)), color="tab:red", lw=0.5)
        ax[1].semilogx(freqs, np.degrees(np.unwrap(np.angle(r))), color="tab:red", lw=0.5)
    _bode(ax[0], ax[1], G, w, color="b", label=f"centric G = {G}")
    _bode(ax[0], ax[1], robust.THESIS_G, w, color="k", ls="--", label="thesis eq. 4.15")
    ax[0].set(ylabel="magnitude [dB]", title="family (samples 1-12, both joints) and G(s)")
    ax[1].set(xlabel="f [Hz]", ylabel="phase [deg]")
    ax[0].legend(fontsize=8)
    ax[0].set_xlim(0.1, 30)
    fig.tight_layout()
    fig.savefig(out / "fig22_family.png", dpi=110)
    plt.close(fig)
    # Fig. 23: lm and its bound.
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.loglog(freqs, lm, "o", color="tab:red", label="lm(w), eq. 3.15")
    ax.loglog(w / (2 * np.pi), np.abs(wdelta(1j * w)), "b", label=f"w_delta = {wdelta}")
    ax.loglog(w / (2 * np.pi), np.abs(robust.THESIS_W_DELTA(1j * w)), "k--",
              label="thesis eq. 4.16")
    ax.set(xlabel="f [Hz]", ylabel="magnitude", title="worst-case multiplicative uncertainty")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig23_uncertainty.png", dpi=110)
    plt.close(fig)
    # Fig. 24: the weights.
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for sys, label in ((wP, "wP"), (wu, "wu"), (wdelta.to_tf(), "w_delta")):
        _bode(ax, None, ct.tf(sys), w, label=label)
    ax.set(xlabel="f [Hz]", ylabel="magnitude [dB]", title="weights of the S/KS/T problem")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig24_weights.png", dpi=110)
    plt.close(fig)
    # Fig. 25: the controllers.
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for name, K in controllers.items():
        _bode(ax[0], ax[1], ct.tf(K), w, label=name, ls="--" if name == "thesis" else "-")
    ax[0].set(ylabel="magnitude [dB]", title="H-infinity controller and its reductions")
    ax[1].set(xlabel="f [Hz]", ylabel="phase [deg]")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig25_controllers.png", dpi=110)
    plt.close(fig)
    # Fig. 26: S and T of the FMU's controller, with the weights' bounds.
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _bode(ax, None, S, w, label="S")
    _bode(ax, None, T, w, label="T")
    _bode(ax, None, 1 / ct.tf(wP), w, ls=":", label="1/|wP|")
    _bode(ax, None, 1 / wdelta.to_tf(), w, ls=":", label="1/|w_delta|")
    ax.set(xlabel="f [Hz]", ylabel="magnitude [dB]", ylim=(-80, 20),
           title=f"closed loop with the {fmu_name} controller and G(s)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig26_loop.png", dpi=110)
    plt.close(fig)


def _norm_row(name: str, r: dict) -> str:
    cells = [f"{r[k]:.4f}" if k in r else "" for k in ("NP", "RS", "RP", "RS_measured",
                                                        "RP_measured")]
    return f"| {name} | " + " | ".join(cells) + " |"


def run(out: Path = RESULTS_DIR / "design", sweep_dir: Path = RESULTS_DIR / "sweep" /
        FAMILY_CONFIG, A: float = 0.001, M: float = 3.0, wB: float = 25.13, wu: float = 0.1,
        plant_order: int = 2, centre: str = "relative-minimax", wdelta_order: int = 1,
        gamma_tol: float = 0.01, wdelta_hf_max: float | None = 1.0,
        reduction: str = "residualize", order: int = 1,
        fmu_controller: str = "reduced", verify: bool = True, workers: int | None = None,
        progress: bool = True, verify_freqs=sweep.DEFAULT_FREQS,
        verify_samples: list[int] | None = None) -> dict:
    """The whole design; writes results/design/ and returns the summary's results.

    ``verify_freqs``, ``verify_samples``: the grid of the co-simulated verification sweep
    (default: the full grid over every sample)."""
    out.mkdir(parents=True, exist_ok=True)
    freqs, resp = load_family(sweep_dir, workers, progress)
    G_zpk = fit_centric_plant(freqs, resp, order=plant_order, method=centre)
    G = G_zpk.to_tf()
    lm = worst_case_uncertainty(freqs, resp, G_zpk)
    wdelta, margins = fit_uncertainty_weight(freqs, lm, order=wdelta_order,
                                             hf_gain_max=wdelta_hf_max)
    wP = robust.performance_weight(A, M, wB)
    wPr = robust.performance_weight(A, M, wB, rounded=True)
    wu_tf = ct.tf(wu, 1)
    syn = robust.synthesize(G, wP, wu_tf, wdelta.to_tf(), gamma_rel_tol=gamma_tol)
    controllers = {"full": ct.ss(syn.K)}
    for k in sorted({order, 2}):
        controllers[f"{reduction}-{k}"] = robust.reduce(syn.K, k, reduction)
    controllers["thesis"] = ct.ss(robust.THESIS_K)
    names = {"reduced": f"{reduction}-{order}", "full": "full", "thesis": "thesis"}
    if fmu_controller not in names:
        raise ValueError(f"fmu_controller {fmu_controller!r}: one of {', '.join(names)}")
    fmu_name = names[fmu_controller]
    lm_w = (2 * np.pi * freqs, lm)
    norms = {name: robustness_or_nan(G, K, wP, wdelta.to_tf(), lm_w)
             for name, K in controllers.items()}
    reproduction = robust.robustness(robust.THESIS_G, robust.THESIS_K, wPr,
                                     robust.THESIS_W_DELTA)
    S, T = robust.loop_functions(G, controllers[fmu_name])
    _figures(out, freqs, resp, G_zpk, lm, wdelta, wP, wu_tf, controllers, fmu_name, S, T)

    lines = ["| controller | NP = max abs(wP S) | RS = max abs(w_delta T) | RP | RS vs lm "
             "| RP vs lm |", "|---|---|---|---|---|---|"]
    lines += [_norm_row(n, r) for n, r in norms.items()]
    lines.append("| thesis: its G, w_delta, K and rounded wP (eq. 4.25-4.27) | "
                 f"{reproduction['NP']:.4f} (0.7704) | {reproduction['RS']:.4f} (0.2171) | "
                 f"{reproduction['RP']:.4f} (0.9874) | | |")
    (out / "norms.md").write_text(
        "NP/RS/RP with our centric G, our w_delta and the exact wP (SPEC section 2 item 3); "
        "'vs lm' uses the measured worst-case uncertainty instead of w_delta. Grid: "
        f"{len(robust.NORM_GRID)} points from 1e-4 to 1e5 rad/s, peaks refined.\n\n"
        + "\n".join(lines) + "\n")
    params = robust.fmu_coefficients(controllers[fmu_name])
    controller_file = {"name": fmu_name, "zpk": robust.zpk_string(controllers[fmu_name]),
                       "parameters": params}
    (out / "controller.json").write_text(json.dumps(controller_file, indent=2) + "\n")
    results = {
        "centric_plant": str(G_zpk), "plant_gain": G_zpk.gain, "plant_poles": G_zpk.poles,
        "centre_criterion": centre,
        "lm_max": float(lm.max()), "lm": lm.tolist(), "freqs_hz": freqs.tolist(),
        "w_delta": str(wdelta), "w_delta_margins": margins,
        "wP": robust.zpk_string(wP), "wP_rounded": robust.zpk_string(wPr), "wu": wu,
        "gamma_opt": syn.gamma_opt, "gamma": syn.gamma, "gamma_rel_tol": gamma_tol,
        "controllers": {n: {"zpk": robust.zpk_string(K), "order": int(ct.ss(K).nstates)}
                        for n, K in controllers.items()},
        "norms": norms, "thesis_reproduction": reproduction,
        "fmu_controller": controller_file, "S": robust.zpk_string(S),
        "T": robust.zpk_string(T),
    }
    if verify:
        print(f"design: verifying {fmu_name} = {controller_file['zpk']} in the co-simulation")
        points = sweep.run(out / "verification", "closed_loop", freqs=verify_freqs,
                           sample_ids=verify_samples, workers=workers, progress=progress,
                           controller=params, model=T)
        good = [p for p in points if not p.error and p.sample >= 1]
        dev = max(abs(complex(p.re, p.im) - T(2j * np.pi * p.f)) / abs(T(2j * np.pi * p.f))
                  for p in good) if good else math.nan
        results["verification"] = {"runs": len(points) // 2,
                                   "failed": sum(1 for p in points if p.error) // 2,
                                   "closed_loop_deviation_max": dev}
        rows = timedomain.run(out / "timedomain", 11, (1.0, 2.0, 4.0), (2,), controller=params)
        results["verification"]["timedomain"] = [vars(m) for m in rows]
    write_summary(out / "summary.json",
                  {"scenario": "design", "sweep": str(sweep_dir), "A": A, "M": M, "wB": wB,
                   "wu": wu, "plant_order": plant_order, "centre": centre,
                   "wdelta_order": wdelta_order, "wdelta_hf_max": wdelta_hf_max,
                   "gamma_tol": gamma_tol,
                   "reduction": reduction, "order": order, "fmu_controller": fmu_controller},
                  results)
    return results


def robustness_or_nan(G, K, wP, wdelta, lm) -> dict:
    """:func:`robust.robustness`, with an unstable loop reported rather than raised."""
    try:
        return robust.robustness(G, K, wP, wdelta, lm)
    except (ValueError, np.linalg.LinAlgError) as e:
        return {"stable": False, "error": str(e)}
