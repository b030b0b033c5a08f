"""Command line: ``python -m orchestration <scenario> [options]``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .paths import RESULTS_DIR


def _start_values(pairs: list[str]) -> dict:
    values = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--set expects NAME=VALUE, got {pair!r}")
        values[name] = float(value)
    return values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m orchestration",
                                     description="Scenarios of the fivebar-fmi study.")
    sub = parser.add_subparsers(dest="scenario", required=True)

    fs = sub.add_parser("freeswing", help="plant alone, zero current, released from rest")
    fs.add_argument("--out", type=Path, default=RESULTS_DIR / "freeswing",
                    help="output folder (default: results/freeswing)")
    fs.add_argument("--stop-time", type=float, default=1.0, help="simulated time [s]")
    fs.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    fs.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="plant parameter or start value, e.g. --set g=0 --set vx_start=-0.3")

    args = parser.parse_args(argv)
    if args.scenario == "freeswing":
        from . import freeswing

        summary = freeswing.run(args.out, args.stop_time, args.step, _start_values(args.set))
        print(json.dumps(summary, indent=2))
        print(f"wrote {args.out}/freeswing.csv, freeswing.png, summary.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
