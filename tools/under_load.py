"""``make test-under-load``: the test suite several times in a row beside a busy machine.

Issue 18 asks for a suite that never flakes: it must pass ``--runs`` times in a row while
every core is kept busy by another process.  This script starts one busy loop per core
(``--load`` processes; each spins in pure Python and never sleeps), runs ``--command``
``--runs`` times one after the other, and stops the load whatever happens.  Each run's exit
status, wall time and the load average at its end are printed and written to ``--out`` as
JSON.  It stops at the first failing run (its output is kept in ``run-K.log``).

Not part of CI: it takes ``--runs`` times the suite's duration, slowed by the load.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import time
from itertools import takewhile
from pathlib import Path


def _spin() -> None:
    """Keep one core busy until killed."""
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF


def _run_once(command: str, log: Path) -> tuple[int, float]:
    start = time.monotonic()
    with log.open("w") as fh:
        rc = subprocess.call(command, shell=True, stdout=fh, stderr=subprocess.STDOUT)
    return rc, time.monotonic() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs in a row (default 5)")
    parser.add_argument("--load", type=int, default=os.cpu_count() or 1,
                        help="busy processes beside the suite (default: one per core)")
    parser.add_argument("--command", default="make test", help="the suite (default: make test)")
    parser.add_argument("--out", type=Path, default=Path("results/under_load"))
    args = parser.parse_args(argv)
    if args.runs < 1 or args.load < 0:
        parser.error("--runs must be >= 1 and --load >= 0")
    args.out.mkdir(parents=True, exist_ok=True)

    spinners = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.load)]
    for p in spinners:
        p.start()
    runs = []
    try:
        for k in range(1, args.runs + 1):
            rc, seconds = _run_once(args.command, args.out / f"run-{k}.log")
            load1 = os.getloadavg()[0]
            runs.append({"run": k, "exit": rc, "seconds": round(seconds, 1),
                         "loadavg_1min": round(load1, 2)})
            print(f"run {k}/{args.runs}: exit {rc}, {seconds:.0f} s, load {load1:.1f}",
                  flush=True)
            if rc != 0:
                print(f"run {k} failed: see {args.out / f'run-{k}.log'}", file=sys.stderr)
                break
    finally:
        for p in spinners:
            p.terminate()
        for p in spinners:
            p.join()
    summary = {"command": args.command, "load_processes": args.load, "cores": os.cpu_count(),
               "runs": runs,
               "passed_in_a_row": len(list(takewhile(lambda r: r["exit"] == 0, runs)))}
    (args.out / "under_load.json").write_text(json.dumps(summary, indent=2) + "\n")
    return 0 if len(runs) == args.runs and all(r["exit"] == 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
