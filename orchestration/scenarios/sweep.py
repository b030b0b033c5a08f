"""Sinusoidal frequency sweeps (thesis Figures 17-19, 22, 27; Tables 5 and 6).

For one configuration of the loop, every (sample, frequency) pair is a run of the closed
loop with the reference circle at that frequency (SPEC section 5).  After the transient has
settled, an integer number of periods (at least 10) gives, per joint, the complex response
of the actuated joint to its reference at the fundamental (DFT, mean removed) and the THD of
the joint's motion.  The family of plants is the min/max envelope over the samples.

Settling rule: recording starts after max(1 s, 2 periods).  The slowest closed-loop pole of
the nominal designs is the feedback linearization's double pole at -40 rad/s (FL alone) or
-21.4 rad/s (robust loop, eq. 4.23-4.24), so 1 s leaves e^-21 of the initial transient; the
``settle`` column (relative change of the phasor between the record's two halves) checks it
for every run (the record holds at least two blocks of the shortest whole number of periods
that spans a whole number of samples).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from orchestration.analysis.samples import table4
from orchestration.analysis.signals import (
    fundamental_phasor,
    fundamental_response,
    periods_for_record,
    thd,
)
from orchestration.cosim.master import Master, SimulationError
from orchestration.cosim.provenance import write_summary

DEFAULT_FREQS = (0.2, 0.5) + tuple(float(f) for f in range(1, 17))
LAMBDA = 40.0

CONFIGS = {
    "fl_measured_nominal": dict(model_source=1, outer_loop=0, samples="nominal",
                                title="FL, model at the measured state, nominal (Fig. 17)"),
    "fl_feedforward_nominal": dict(model_source=2, outer_loop=0, samples="nominal",
                                   title="FL, precomputed model, nominal (Fig. 18)"),
    "fl_feedforward": dict(model_source=2, outer_loop=0, samples="all",
                           title="FL, precomputed model, uncertain samples (Fig. 19, Table 5)"),
    "closed_loop": dict(model_source=2, outer_loop=2, samples="all",
                        title="robust closed loop, uncertain samples (Fig. 27, Table 6)"),
}
THESIS_THD = {"fl_feedforward": "data/thesis_table5_thd.csv",
              "closed_loop": "data/thesis_table6_thd.csv"}


@dataclass
class Point:
    """The response of one joint of one sample at one frequency."""

    sample: int
    f: float
    joint: int
    re: float
    im: float
    mag_db: float
    phase_deg: float
    thd_db: float
    settle: float
    periods: int
    error: str = ""


def _job(master: Master, sample: int, params: dict, f: float, model_source: int,
         outer_loop: int, h: float, controller: dict | None = None) -> list[Point]:
    # At least 10 periods, and at least two blocks of the shortest exact number of periods
    # (for the settling check below).
    block_periods, block = periods_for_record(f, h, min_periods=1)
    n_periods, n_samples = periods_for_record(f, h, min_periods=max(10, 2 * block_periods))
    settle = math.ceil(max(1.0, 2.0 / f) * f) / f  # whole periods, at least 1 s
    k0 = int(round(settle / h))
    t_end = (k0 + n_samples - 1) * h
    ctrl = dict(controller or {}) | {"f_ref": f, "model_source": model_source,
                                     "outer_loop": outer_loop}
    record = ("plant.theta11", "plant.theta21", "controller.theta11_ref",
              "controller.theta21_ref")
    try:
        r = master.run(t_end, h, params, ctrl, record)
    except SimulationError as e:
        return [Point(sample, f, j, *(math.nan,) * 6, n_periods, str(e)) for j in (1, 2)]
    # Settling check: the phasor over the first and over the last block.
    points = []
    for j in (1, 2):
        y = r[f"plant.theta{j}1"][k0:]
        u = r[f"controller.theta{j}1_ref"][k0:]
        g = fundamental_response(u, y, f, h)
        first = fundamental_phasor(y[:block], f, h)
        last = fundamental_phasor(y[-block:], f, h)
        change = abs(last - first) / abs(first)
        points.append(Point(sample, f, j, g.real, g.imag, 20 * math.log10(abs(g)),
                            math.degrees(math.atan2(g.imag, g.real)), thd(y, 1.0 / h),
                            change, n_periods))
    return points


_WORKER: Master | None = None


def _worker_init() -> None:
    global _WORKER  # one master (two FMU instances) per worker process
    _WORKER = Master()


def _worker_job(args) -> list[Point]:
    return _job(_WORKER, *args)


class SweepInterrupted(RuntimeError):
    """A sweep stopped before its end (a worker died, or Ctrl-C); the finished runs are
    saved and rerunning the same sweep resumes."""


def _job_key(job: tuple) -> str:
    """What a run's result depends on: the job and the FMU binaries."""
    from orchestration.cosim.master import fmu_checksum
    from orchestration.cosim.paths import CONTROLLER_FMU, PLANT_FMU

    sample, params, f, ms, loop, h, *rest = job
    data = [fmu_checksum(PLANT_FMU), fmu_checksum(CONTROLLER_FMU), sample,
            sorted(params.items()), repr(float(f)), ms, loop, repr(float(h)),
            sorted((rest[0] or {}).items()) if rest else []]
    return hashlib.sha256(json.dumps(data, default=repr).encode()).hexdigest()


def _run_file(store: Path, job: tuple) -> Path:
    return store / f"sample{job[0]:02d}_f{float(job[2]):g}Hz.json"


def _load_done(store: Path, job: tuple) -> list[Point] | None:
    path = _run_file(store, job)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None  # a partial write: recompute
    if data.get("key") != _job_key(job):
        return None  # another configuration, parameter set or FMU build
    return [Point(**p) for p in data["points"]]


def _save(store: Path, job: tuple, points: list[Point]) -> None:
    path = _run_file(store, job)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"key": _job_key(job), "points": [asdict(p) for p in points]}))
    os.replace(tmp, path)  # atomic: a run file is either whole or absent


def run_points(jobs: list[tuple], workers: int = 1, progress: bool = True,
               store: Path | None = None) -> list[Point]:
    """Run (sample, params, f, model_source, outer_loop, h[, controller parameters]) jobs
    serially or in a pool.

    The order of the results is the order of the jobs, whatever the number of workers, and
    each run starts from a reset instance: a pool gives the serial results bit for bit.

    With ``store``, every finished run is saved there at once (one file per run, written
    atomically), runs already saved for the same job and FMU binaries are not run again,
    and a worker that dies or a Ctrl-C stops the sweep with :class:`SweepInterrupted` (or
    KeyboardInterrupt) with the finished runs kept: rerunning resumes."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    from tqdm import tqdm

    results: list[list[Point] | None] = [None] * len(jobs)
    if store is not None:
        store.mkdir(parents=True, exist_ok=True)
        for i, job in enumerate(jobs):
            results[i] = _load_done(store, job)
    todo = [i for i, r in enumerate(results) if r is None]
    done_before = len(jobs) - len(todo)
    if done_before:
        print(f"resuming: {done_before} of {len(jobs)} runs already done in {store}")
    bar = tqdm(total=len(jobs), initial=done_before, unit="run", disable=not progress,
               smoothing=0.1)

    def finish(i: int, points: list[Point]) -> None:
        results[i] = points
        if store is not None:
            _save(store, jobs[i], points)
        bar.update()

    def saved() -> str:
        n = sum(r is not None for r in results)
        return f"{n} of {len(jobs)} runs are saved" + (f" in {store}" if store else "")

    try:
        if workers <= 1 or len(todo) <= 1:
            master = Master()
            for i in todo:
                finish(i, _job(master, *jobs[i]))
            master.close()
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=_worker_init) as pool:
                futures = {pool.submit(_worker_job, jobs[i]): i for i in todo}
                try:
                    for fut in as_completed(futures):
                        finish(futures[fut], fut.result())
                except BaseException:
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise
    except BrokenProcessPool as e:
        raise SweepInterrupted(f"a worker process died (killed?); {saved()}; run the same "
                               "sweep again to compute the rest") from e
    except KeyboardInterrupt:
        bar.close()
        print(f"\ninterrupted: {saved()}; run the same sweep again to resume")
        raise
    bar.close()
    return [p for points in results for p in points]


def nominal_response(config: str, freqs: np.ndarray) -> np.ndarray:
    """The design model of the configuration at j 2 pi f: G0 = lambda^2/(s + lambda)^2
    (eq. 3.5, with the erratum of SPEC section 2) or T = G0 K / (1 + G0 K) with K of
    eq. 4.22 for the robust loop."""
    s = 2j * np.pi * np.asarray(freqs)
    g0 = LAMBDA**2 / (s + LAMBDA) ** 2
    if CONFIGS[config]["outer_loop"] != 2:
        return g0
    k = 1.7 * (s + 24.0) / (s + 0.025)
    return g0 * k / (1 + g0 * k)


def envelope(points: list[Point], exclude_nominal: bool = True) -> dict:
    """Per joint and frequency: min/max magnitude [dB] and phase [deg] over the samples."""
    env: dict = {}
    for p in points:
        if (exclude_nominal and p.sample == 0 and any(q.sample for q in points)) or p.error:
            continue
        e = env.setdefault((p.joint, p.f), [math.inf, -math.inf, math.inf, -math.inf])
        e[0], e[1] = min(e[0], p.mag_db), max(e[1], p.mag_db)
        e[2], e[3] = min(e[2], p.phase_deg), max(e[3], p.phase_deg)
    return env


def plot_bode(points: list[Point], config: str, path: Path, model=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = envelope(points)
    fine = np.logspace(np.log10(0.1), np.log10(20), 400)
    model = (nominal_response(config, fine) if model is None
             else np.array([model(2j * np.pi * f) for f in fine]))
    fig, ax = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for col, joint in enumerate((1, 2)):
        fs = sorted(f for j, f in env if j == joint)
        e = np.array([env[(joint, f)] for f in fs])
        for row, (lo, hi, ylabel) in enumerate(((0, 1, "magnitude [dB]"),
                                                (2, 3, "phase [deg]"))):
            a = ax[row, col]
            if len(fs) and np.any(e[:, hi] > e[:, lo]):
                a.fill_between(fs, e[:, lo], e[:, hi], color="tab:red", alpha=0.3,
                               label="family (min/max over samples)")
            for s in sorted({p.sample for p in points}):
                pts = sorted((p for p in points if p.sample == s and p.joint == joint
                              and not p.error), key=lambda p: p.f)
                y = [p.mag_db if row == 0 else p.phase_deg for p in pts]
                a.plot([p.f for p in pts], y, "o-" if s == 0 else "-", ms=3,
                       lw=1.5 if s == 0 else 0.5, color="k" if s == 0 else "tab:red",
                       label="sample 0 (nominal parameters)" if s == 0 else None)
            curve = 20 * np.log10(np.abs(model)) if row == 0 else np.degrees(np.angle(model))
            a.plot(fine, curve, "b", lw=1, label="design model")
            a.set_xscale("log")
            a.set_ylabel(ylabel)
            a.grid(True, which="both", lw=0.3)
        ax[0, col].set_title(f"theta{joint}1 / theta{joint}1_ref")
        ax[1, col].set_xlabel("f [Hz]")
    ax[0, 0].legend(fontsize=8, loc="lower left")
    fig.suptitle(CONFIGS[config]["title"])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def thesis_thd(config: str) -> dict[tuple[int, float], float]:
    if config not in THESIS_THD:
        return {}
    text = resources.files("orchestration").joinpath(THESIS_THD[config]).read_text()
    out = {}
    for row in csv.DictReader(text.splitlines()):
        for key, value in row.items():
            if key.endswith("Hz"):
                out[(int(row["sample"]), float(key[:-2]))] = float(value)
    return out


def thd_table(points: list[Point], config: str, joint: int = 1) -> str:
    """Tables 5/6 layout: rows samples, columns frequencies; ours / the thesis's [dB]."""
    freqs = sorted({p.f for p in points})
    samples = sorted({p.sample for p in points})
    thesis = thesis_thd(config)
    head = "| sample | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |"
    lines = [head, "|---" * (len(freqs) + 1) + "|"]
    by = {(p.sample, p.f): p for p in points if p.joint == joint}
    for s in samples:
        cells = []
        for f in freqs:
            p = by.get((s, f))
            ours = f"{p.thd_db:.1f}" if p and not p.error else "failed"
            ref = thesis.get((s, f))
            cells.append(ours if ref is None else f"{ours} / {ref:.2f}")
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_thd_comparison(open_loop: list[Point], closed: list[Point], path: Path) -> None:
    """Figure 29: mean and standard deviation of the THD over the samples, per frequency."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for pts, label in ((open_loop, "FL, precomputed model (open loop)"),
                       (closed, "robust closed loop")):
        freqs = sorted({p.f for p in pts})
        vals = [[p.thd_db for p in pts if p.f == f and p.joint == 1 and p.sample and
                 not p.error] for f in freqs]
        mean = [np.mean(v) if v else np.nan for v in vals]
        std = [np.std(v) if v else np.nan for v in vals]
        ax.errorbar(freqs, mean, yerr=std, marker="o", capsize=3, label=label)
    ax.set(xlabel="f [Hz]", ylabel="THD of theta11 [dBc]",
           title="THD over the uncertain samples: mean +/- std (Fig. 29)")
    ax.grid(True, lw=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_points(points: list[Point], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(Point.__dataclass_fields__))
        writer.writeheader()
        for p in points:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v)
                             for k, v in asdict(p).items()})


def read_points(path: Path) -> list[Point]:
    with open(path) as fh:
        return [Point(int(r["sample"]), float(r["f"]), int(r["joint"]), float(r["re"]),
                      float(r["im"]), float(r["mag_db"]), float(r["phase_deg"]),
                      float(r["thd_db"]), float(r["settle"]), int(r["periods"]), r["error"])
                for r in csv.DictReader(fh)]


def run(out: Path, config: str = "fl_feedforward", freqs=DEFAULT_FREQS,
        samples: list[dict] | None = None, sample_ids: list[int] | None = None,
        h: float = 1e-3, workers: int | None = None, progress: bool = True,
        controller: dict | None = None, model=None) -> list[Point]:
    """Sweep one configuration; write responses, envelope, Bode figure, THD tables.

    ``controller``: extra controller parameters (e.g. K.b, K.a of a designed K);
    ``model``: the design model drawn in the Bode figure (default :func:`nominal_response`
    of the configuration), a callable of s."""
    if config not in CONFIGS:
        raise ValueError(f"unknown configuration {config!r}: one of {', '.join(CONFIGS)}")
    cfg = CONFIGS[config]
    samples = samples if samples is not None else table4()
    if sample_ids is None:
        sample_ids = [0] if cfg["samples"] == "nominal" else list(range(len(samples)))
    workers = workers or len(os.sched_getaffinity(0))
    jobs = [(s, dict(samples[s]), float(f), cfg["model_source"], cfg["outer_loop"], h,
             controller) for s in sample_ids for f in freqs]
    t0 = time.perf_counter()
    points = run_points(jobs, workers, progress, store=out / "runs")
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    write_points(points, out / "responses.csv")
    env = envelope(points)
    with open(out / "envelope.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["joint", "f", "mag_db_min", "mag_db_max", "phase_deg_min", "phase_deg_max"])
        for (joint, f), e in sorted(env.items()):
            w.writerow([joint, f, *e])
    plot_bode(points, config, out / "bode.png", model)
    for joint in (1, 2):
        (out / f"thd_theta{joint}1.md").write_text(thd_table(points, config, joint))
    other = {"fl_feedforward": "closed_loop", "closed_loop": "fl_feedforward"}.get(config)
    if other and (out.parent / other / "responses.csv").exists():
        mine, theirs = points, read_points(out.parent / other / "responses.csv")
        ol, cl = (mine, theirs) if config == "fl_feedforward" else (theirs, mine)
        plot_thd_comparison(ol, cl, out.parent / "thd_comparison.png")
    with open(out / "failed.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["sample", "f", "error"])
        for p in points:
            if p.error and p.joint == 1:
                w.writerow([p.sample, p.f, p.error])
    good = [p for p in points if not p.error]
    write_summary(out / "summary.json",
                  {"scenario": "sweep", "config": config, **{k: v for k, v in cfg.items()},
                   "freqs_Hz": list(freqs), "samples": sample_ids, "step_s": h,
                   "workers": workers, "controller": controller or {}},
                  {"runs": len(jobs), "failed": len(points) - len(good), "wall_s": wall,
                   "thd_db_range": [min(p.thd_db for p in good), max(p.thd_db for p in good)]
                   if good else None,
                   "settle_max": max((p.settle for p in good), default=None)})
    return points
