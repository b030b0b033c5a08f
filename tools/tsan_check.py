"""ThreadSanitizer run of ``make sanitize`` / ``make tsan`` (issue 21).

Runs the native check harness built with ``-fsanitize=thread`` (``build/tsan/fmu_check``)
on the four FMU binaries of the same build: for the five-bar and the RRR arm, the closed
loop of the harness's own checks, then ``--threads`` closed loops of separate instances in
as many threads at once, each bit-identical to the first run.  Fails on any ThreadSanitizer
report or failed check.  A control run then steps one pair of instances from two threads
(illegal in FMI): ThreadSanitizer must report the races, or the check itself is broken.
The GUIDs and the wiring come from the shipped FMUs
(:func:`orchestration.scenarios.bench.native_host_args`); the binaries are replaced by the
TSan ones.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from orchestration.cosim.paths import (  # noqa: E402
    CONTROLLER_FMU,
    PLANT_FMU,
    RRR_CONTROLLER_FMU,
    RRR_PLANT_FMU,
)
from orchestration.scenarios.bench import native_host_args  # noqa: E402


def run(build: Path, plant: Path, controller: Path, seconds: float, threads: int,
        shared: bool = False) -> str:
    args = native_host_args(plant, controller)
    args[0] = str(build / Path(args[0]).name)  # the TSan binaries
    args[2] = str(build / Path(args[2]).name)
    env = dict(os.environ, TSAN_OPTIONS="halt_on_error=1:exitcode=66:report_signal_unsafe=0")
    out = subprocess.run([str(build / "fmu_check"), *args, str(seconds), "-", "-",
                          str(-threads if shared else threads)],
                         capture_output=True, text=True, timeout=1200, env=env)
    name = Path(args[0]).stem
    if shared:  # the control: one pair of instances from several threads must race
        if "WARNING: ThreadSanitizer: data race" not in out.stderr:
            raise SystemExit(f"tsan: {name}: no race reported for one instance stepped from "
                             f"{threads} threads: ThreadSanitizer is not working")
        return f"{name}: one instance from {threads} threads: data race reported (control)"
    if out.returncode != 0 or "ThreadSanitizer" in out.stderr:
        sys.stderr.write(out.stdout + out.stderr[-6000:])
        raise SystemExit(f"tsan: {name}: exit status {out.returncode}")
    return f"{name}: {out.stdout.strip()} (0 ThreadSanitizer reports)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=Path("build/tsan"))
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--threads", type=int, default=4)
    a = ap.parse_args()
    for plant, controller in ((PLANT_FMU, CONTROLLER_FMU), (RRR_PLANT_FMU, RRR_CONTROLLER_FMU)):
        print("tsan", run(a.build, plant, controller, a.seconds, a.threads), flush=True)
    # The control: the same tool reports the races of one instance shared by two threads.
    print("tsan", run(a.build, PLANT_FMU, CONTROLLER_FMU, 0.2, 2, shared=True), flush=True)


if __name__ == "__main__":
    main()
