"""Command line: ``python -m orchestration <scenario> [options]``."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from orchestration.cosim.paths import RESULTS_DIR


def _values(pairs: list[str]) -> dict:
    values = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--set expects NAME=VALUE, got {pair!r}")
        values[name] = float(value)
    return values


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x.strip()]


def _names(text: str | None) -> list[str] | None:
    return [x.strip() for x in text.split(",") if x.strip()] if text else None


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _controller(path: Path | None) -> dict | None:
    """Controller parameters from a JSON file such as results/design/controller.json."""
    if path is None:
        return None
    data = json.loads(Path(path).read_text())
    return data.get("parameters", data)


def _samples(path: Path | None):
    from orchestration.analysis import samples

    return samples.read_csv(path) if path else samples.table4()


def main(argv: list[str] | None = None) -> int:
    from orchestration.cosim.engine import EngineLost
    from orchestration.cosim.store import StoreLocked
    from orchestration.scenarios.sweep import SweepInterrupted

    try:
        return _main(argv)
    except (SweepInterrupted, StoreLocked, EngineLost) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


def _main(argv: list[str] | None = None) -> int:
    from orchestration.scenarios.sweep import CONFIGS, DEFAULT_FREQS

    parser = argparse.ArgumentParser(prog="python -m orchestration",
                                     description="Scenarios of the fivebar-fmi study. Results "
                                     "go to results/<scenario>/ (CSV, PNG, summary.json).")
    sub = parser.add_subparsers(dest="scenario", required=True)

    fs = sub.add_parser("freeswing", help="plant alone, zero current, released from rest")
    fs.add_argument("--out", type=Path, default=RESULTS_DIR / "freeswing")
    fs.add_argument("--stop-time", type=float, default=1.0, help="simulated time [s]")
    fs.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    fs.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="plant parameter or start value, e.g. --set g=0 --set vx_start=-0.3")

    td = sub.add_parser("timedomain", help="closed loop on one sample: Table 7, Figs 30-32")
    td.add_argument("--out", type=Path, default=RESULTS_DIR / "timedomain")
    td.add_argument("--sample", type=int, default=11, help="sample of the set (default 11)")
    td.add_argument("--samples-csv", type=Path, help="parameter set (default: Table 4)")
    td.add_argument("--freqs", type=_floats, default=[1.0, 2.0, 4.0], help="e.g. 1,2,4")
    td.add_argument("--loops", type=_ints, default=[0, 1, 2],
                    help="outer-loop modes: 0 FL only, 1 unity feedback, 2 robust K, 3 robust K "
                    "with feedforward, 4 FL with feedforward")
    td.add_argument("--model-source", type=int, default=2, choices=(1, 2))
    td.add_argument("--t-end", type=float, default=2.0, help="simulated time per run [s]")
    td.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    td.add_argument("--controller", type=Path, help="controller parameters (JSON), e.g. "
                    "results/design/controller.json (default: the FMU's K of eq. 4.22)")
    td.add_argument("--i-max", type=float, default=0.0,
                    help="motor current limit [A] in plant and controller (0: none; the "
                    "thesis's drives: 8)")

    sw = sub.add_parser("sweep", help="frequency sweep over samples: Figs 17-19, 27, Tables 5-6")
    sw.add_argument("--config", choices=sorted(CONFIGS), default="fl_feedforward",
                    help="; ".join(f"{k}: {v['title']}" for k, v in CONFIGS.items()))
    sw.add_argument("--out", type=Path, help="default: results/sweep/<config>")
    sw.add_argument("--freqs", type=_floats, default=list(DEFAULT_FREQS),
                    help="comma-separated [Hz], default 0.2,0.5,1,2,...,16")
    sw.add_argument("--samples", type=_ints, help="sample numbers, e.g. 0,1,11 (default: "
                    "the configuration's)")
    sw.add_argument("--samples-csv", type=Path, help="parameter set (default: Table 4)")
    sw.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    sw.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--controller", type=Path, help="controller parameters (JSON)")
    sw.add_argument("--lock-wait", type=float, default=600.0, help="seconds to wait for "
                    "another sweep of the same store before refusing (default 600)")
    sw.add_argument("--export-only", action="store_true", help="compute nothing: export "
                    "responses.csv, envelope.csv and the figures from the store")

    ds = sub.add_parser("design", help="robust design of section 4.4 from the swept family")
    ds.add_argument("--out", type=Path, default=RESULTS_DIR / "design")
    ds.add_argument("--sweep-dir", type=Path, default=RESULTS_DIR / "sweep" / "fl_feedforward",
                    help="the FL family's sweep (run first if missing)")
    ds.add_argument("--A", type=float, default=0.001, help="wP: steady-state error bound")
    ds.add_argument("--M", type=float, default=3.0, help="wP: peak of S")
    ds.add_argument("--wB", type=float, default=25.13, help="wP: bandwidth [rad/s]")
    ds.add_argument("--wu", type=float, default=0.1, help="control weight (constant)")
    ds.add_argument("--plant-order", type=int, default=2, help="poles of the centric G")
    ds.add_argument("--centre", choices=("relative-minimax", "log-ls", "minimax"),
                    default="relative-minimax", help="criterion of the centric fit")
    ds.add_argument("--wdelta-order", type=int, default=2, help="order of w_delta")
    ds.add_argument("--wdelta-hf-max", type=float, default=2.0,
                    help="cap of abs(w_delta) above the identified band (0: none)")
    ds.add_argument("--wdelta-margin", type=float, default=0.10,
                    help="w_delta covers (1 + margin) lm at the fitted frequencies")
    ds.add_argument("--gamma-tol", type=float, default=0.01,
                    help="synthesize at gamma_opt * (1 + tol)")
    ds.add_argument("--reduction", choices=("fixed-structure", "residualize", "truncate"),
                    default="fixed-structure",
                    help="the shipped candidates: the RP-optimal fixed-structure first and "
                    "second order, or a balanced reduction of orders 1 and 2 (then the full "
                    "K)")
    ds.add_argument("--order", type=int, default=1,
                    help="order of the 'reduced' controller (--fmu-controller reduced)")
    ds.add_argument("--fmu-controller", choices=("shipped", "reduced", "full", "thesis"),
                    default="shipped", help="the controller written to controller.json "
                    "(shipped: the lowest order passing both gates)")
    ds.add_argument("--lm-grid", choices=("dense", "family"), default="dense",
                    help="lm on the dense 0.2-30 Hz identification grid (its own sweep) or "
                    "on the family sweep's frequencies")
    ds.add_argument("--no-twotone", action="store_true",
                    help="skip the two-tone identification of the 2x2 uncertainty")
    ds.add_argument("--worstcase-n", type=int, default=500,
                    help="LHS points of the worst-case search of the parameter box (0: none)")
    ds.add_argument("--no-verify", action="store_true",
                    help="skip the co-simulated verification")
    ds.add_argument("--jobs", type=int, default=None, help="worker processes")

    rp = sub.add_parser("reproduce", help="the whole study and its report against the thesis")
    rp.add_argument("--out", type=Path, default=RESULTS_DIR / "report")
    rp.add_argument("--quick", action="store_true",
                    help="coarse grid (1, 2, 4, 8, 16 Hz) and samples 0, 1, 4, 11, 12")
    rp.add_argument("--jobs", type=int, default=None, help="worker processes")

    rr = sub.add_parser("rrr", help="the RRR arm of section 4.1: FL against FL + K, nominal "
                        "and uncertain (Figs 11-12)")
    rr.add_argument("--out", type=Path, default=RESULTS_DIR / "rrr")
    rr.add_argument("--freqs", type=_floats, default=[0.5, 1.0, 2.0], help="e.g. 0.5,1,2")
    rr.add_argument("--samples", type=int, default=10, help="Latin-hypercube samples")
    rr.add_argument("--seed", type=int, default=0)
    rr.add_argument("--inertial-tol", type=float, default=0.20, help="masses and inertias")
    rr.add_argument("--length-tol", type=float, default=0.05, help="lengths")
    rr.add_argument("--t-end", type=float, default=2.0, help="simulated time per run [s]")
    rr.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    rr.add_argument("--jobs", type=int, default=1, help="worker processes (default 1: serial)")

    mx = sub.add_parser("model-exchange", help="the plants' Model Exchange interface under "
                        "fmpy's CVode against their CS integrator: agreement, steps, wall time")
    mx.add_argument("--out", type=Path, default=RESULTS_DIR / "model_exchange")
    mx.add_argument("--repeats", type=int, default=3, help="paired runs per case (median)")
    cp = sub.add_parser("compare", help="PD, CTC, SMC, DOBC+CTC beside FL+K on several "
                        "trajectories over the Table 4 family, with and without the 8 A limit")
    cp.add_argument("--out", type=Path, default=RESULTS_DIR / "compare")
    cp.add_argument("--controllers", help="comma-separated names (default: all)")
    cp.add_argument("--trajectories", help="comma-separated names (default: all)")
    cp.add_argument("--samples", type=_ints, help="sample numbers (default: all 13)")
    cp.add_argument("--csv", type=Path, action="append", default=[], metavar="PATH",
                    help="a trajectory table (columns time, x, y; at most 32 rows) run as "
                    "csv_<stem> beside the named trajectories (repeatable)")
    cp.add_argument("--jobs", type=int, default=None, help="worker processes")
    cp.add_argument("--animation", action="store_true",
                    help="also draw the mechanism tracking a trajectory (animation.gif)")

    lhs = sub.add_parser("samples", help="generate a Latin-hypercube parameter set (CSV)")
    lhs.add_argument("--out", type=Path, default=RESULTS_DIR / "samples.csv")
    lhs.add_argument("--n", type=int, default=10, help="Latin-hypercube samples")
    lhs.add_argument("--seed", type=int, default=0)
    lhs.add_argument("--inertial-tol", type=float, default=0.10, help="masses and inertias")
    lhs.add_argument("--length-tol", type=float, default=0.05, help="lengths")
    lhs.add_argument("--candidates", type=int, default=5, help="best of N by maximin")

    mc = sub.add_parser("montecarlo", help="Monte Carlo over the parameter box of SPEC "
                        "section 5: lm(w) of N samples against the 12-sample family and "
                        "w_delta")
    mc.add_argument("--out", type=Path, help="default: results/montecarlo/<method>-seed<seed>")
    mc.add_argument("--n", type=int, default=1000, help="samples (default 1000)")
    mc.add_argument("--method", choices=("lhs", "sobol"), default="lhs",
                    help="maximin Latin hypercube (default) or scrambled Sobol")
    mc.add_argument("--seed", type=int, default=0)
    mc.add_argument("--freqs", type=_floats, default=[2.0, 4.0, 8.0, 16.0],
                    help="comma-separated [Hz], default 2,4,8,16")
    mc.add_argument("--inertial-tol", type=float, default=0.10, help="masses and inertias")
    mc.add_argument("--length-tol", type=float, default=0.05, help="lengths")
    mc.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    mc.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    mc.add_argument("--no-progress", action="store_true", help="no progress bar")

    for p in (sw, ds, rp, rr, mc):
        p.add_argument("--engine", choices=("local", "dask"), default="local",
                       help="local process pool (default) or Dask (a LocalCluster of --jobs "
                       "workers, or the cluster of --scheduler)")
        p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: "
                       "$DASK_SCHEDULER_ADDRESS; implies --engine dask)")
    for p in (td, sw, ds, rp, rr, cp, mc):
        p.add_argument("--python-loop", action="store_true",
                       help="step with the readable Python loop instead of the native inner "
                       "loop (same results, bit for bit; slower)")
    args = parser.parse_args(argv)
    if getattr(args, "python_loop", False):
        os.environ["FIVEBAR_PYTHON_LOOP"] = "1"  # read by every Master, workers included
    if hasattr(args, "engine"):
        from orchestration.scenarios import sweep

        scheduler = args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
        if args.engine == "dask" or args.scheduler:
            sweep.set_engine("dask", scheduler)
    if args.scenario == "freeswing":
        from orchestration.scenarios import freeswing

        summary = freeswing.run(args.out, args.stop_time, args.step, _values(args.set))
        print(json.dumps(summary, indent=2))
        print(f"wrote {args.out}/freeswing.csv, freeswing.png, summary.json")
    elif args.scenario == "timedomain":
        from orchestration.scenarios import timedomain

        timedomain.run(args.out, args.sample, args.freqs, args.loops, args.model_source,
                       args.t_end, args.step, _samples(args.samples_csv),
                       controller=_controller(args.controller), i_max=args.i_max)
        print(f"wrote {args.out}/table7.md, table7.csv, one CSV and PNG per run, summary.json")
    elif args.scenario == "sweep":
        from orchestration.scenarios import sweep

        out = args.out or RESULTS_DIR / "sweep" / args.config
        points = sweep.run(out, args.config, args.freqs, _samples(args.samples_csv),
                           args.samples, args.step, args.jobs, not args.no_progress,
                           _controller(args.controller), lock_wait=args.lock_wait,
                           export_only=args.export_only)
        failed = sum(1 for p in points if p.error)
        print(f"{len(points) // 2} runs, {failed // 2} failed; wrote {out}/responses.csv, "
              "envelope.csv, bode.png, thd_theta11.md, thd_theta21.md, summary.json")
    elif args.scenario == "design":
        from orchestration.scenarios import design

        r = design.run(args.out, args.sweep_dir, args.A, args.M, args.wB, args.wu,
                       args.plant_order, args.centre, args.wdelta_order, args.gamma_tol,
                       args.wdelta_hf_max or None, args.reduction, args.order,
                       args.fmu_controller, not args.no_verify, args.jobs,
                       lm_freqs=design.LM_FREQS if args.lm_grid == "dense" else None,
                       wdelta_margin=args.wdelta_margin,
                       twotone_pairs=() if args.no_twotone else design.TWOTONE_PAIRS,
                       worstcase_n=args.worstcase_n)
        print(f"centric G = {r['centric_plant']}, w_delta = {r['w_delta']}, "
              f"gamma_opt = {r['gamma_opt']:.4f}, synthesized at {r['gamma']:.4f}")
        for name, c in r["controllers"].items():
            n = r["norms"][name]
            print(f"  {name}: {c['zpk']}: NP {n.get('NP', math.nan):.4f} "
                  f"RS {n.get('RS', math.nan):.4f} RP {n.get('RP', math.nan):.4f}")
        cert = r["certificate"]
        print(f"shipped {cert['controller']['name']} = {cert['controller']['zpk']}: gate (a) "
              f"RP {cert['gate_a']['value']:.4f}, gate (b) {cert['gate_b']['value']:.4f}: "
              f"{'passes' if cert['passed'] else 'does NOT pass'} both gates")
        print(f"wrote {args.out}/controller.json ({r['fmu_controller']['name']}), "
              "certificate.md, norms.md, design figures, summary.json")
    elif args.scenario == "reproduce":
        from orchestration.scenarios import report

        report.run(args.out, args.quick, args.jobs)
    elif args.scenario == "rrr":
        from orchestration.scenarios import rrr

        r = rrr.run(args.out, args.freqs, args.samples, args.seed, args.t_end, args.step,
                    args.inertial_tol, args.length_tol, workers=args.jobs)
        print((args.out / "table.md").read_text())
        print(f"{r['runs']} runs, {r['failed']} failed; wrote {args.out}/table.md, rmse.csv, "
              "improvement.csv, samples.csv, fig11_*.png, fig12_*.png, summary.json")
    elif args.scenario == "model-exchange":
        from orchestration.scenarios import model_exchange

        model_exchange.run(args.out, args.repeats)
        print((args.out / "summary.md").read_text())
        print(f"wrote {args.out}/summary.json, summary.md")
    elif args.scenario == "compare":
        from orchestration.scenarios import compare

        r = compare.run(args.out, _names(args.controllers), _names(args.trajectories),
                        args.samples, args.jobs, args.csv)
        print((args.out / "ranking.md").read_text())
        if args.animation:
            from orchestration.scenarios import animation

            animation.run(args.out / "animation.gif")
        print(f"{r['runs']} runs, {r['failed']} failed; wrote {args.out}/table.md, "
              "ranking.md, runs.csv, error_*.png, workspace.png, summary.json")
    elif args.scenario == "montecarlo":
        from orchestration.scenarios import montecarlo

        out = args.out or RESULTS_DIR / "montecarlo" / f"{args.method}-seed{args.seed}"
        r = montecarlo.run(out, args.n, args.freqs, args.method, args.seed, args.inertial_tol,
                           args.length_tol, args.step, args.jobs, not args.no_progress)
        print((out / "table.md").read_text())
        print(f"{r['runs']} runs ({r['runs_computed']} computed), {r['failed']} failed, "
              f"{r['wall_s']:.0f} s; wrote "
              f"{out}/table.md, lm_quantiles.csv, samples.csv, montecarlo.png, summary.json")
    elif args.scenario == "samples":
        from orchestration.analysis import samples

        sets = samples.generate(args.n, args.seed, args.inertial_tol, args.length_tol,
                                args.candidates)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        samples.write_csv(sets, args.out)
        print(f"wrote {len(sets)} samples (0 nominal, 1..{args.n} Latin hypercube, "
              f"{args.n + 1}-{args.n + 2} bounds) to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
