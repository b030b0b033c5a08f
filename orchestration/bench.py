"""Per-step cost of driving the plant FMU from Python with fmpy's low-level calls.

Compare with the native C loop of ``bench/plant_freeswing.c`` (``make bench`` runs both):
the difference is the cost of the Python side of a master.
"""

from __future__ import annotations

import ctypes as ct
import shutil
import tempfile
import time

from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Warning,
)
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks

from .paths import PLANT_FMU, require


def plant_freeswing(repeats: int = 5, steps: int = 1000, h: float = 1e-3) -> dict:
    """Best-of-``repeats`` wall time of ``steps`` fmi2DoStep + fmi2GetReal calls."""
    md = read_model_description(str(require(PLANT_FMU)))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    out_names = ["theta11", "theta21", "omega11", "omega21"]
    out_vr = (ct.c_uint * len(out_names))(*[vrs[n] for n in out_names])
    out_val = (ct.c_double * len(out_names))()
    directory = tempfile.mkdtemp()
    try:
        extract(str(PLANT_FMU), directory)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=directory,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        warnings = []

        def log(_env, _name, status, _category, message):
            if status > fmi2Warning:
                print(f"FMU error: {message.decode()}")
            warnings.append(status)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = _fmpy_callbacks.allocateMemory
        callbacks.freeMemory = _fmpy_callbacks.freeMemory
        slave.instantiate(callbacks=callbacks)
        best_step = best_total = float("inf")
        for _ in range(repeats):
            slave.reset()
            slave.setupExperiment(startTime=0.0)
            slave.setReal([vrs["vx_start"]], [0.0])
            slave.enterInitializationMode()
            slave.exitInitializationMode()
            do_step, get_real, comp = slave.fmi2DoStep, slave.fmi2GetReal, slave.component
            t0 = time.perf_counter()
            for k in range(steps):
                do_step(comp, k * h, h, 1)
                get_real(comp, out_vr, len(out_names), out_val)
            best_total = min(best_total, time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(steps):
                get_real(comp, out_vr, len(out_names), out_val)
            best_step = min(best_step, time.perf_counter() - t0)
        n_rhs = slave.getReal([vrs["n_rhs"]])[0]
        slave.freeInstance()
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return {"per_step_us": 1e6 * best_total / steps,
            "get_real_us": 1e6 * best_step / steps, "n_rhs": n_rhs}


def main() -> None:
    r = plant_freeswing()
    print("plant free swing from Python (fmpy low-level calls, best of 5)")
    print(f"  per 1 ms step (fmi2DoStep + fmi2GetReal of 4 outputs): {r['per_step_us']:.2f} us")
    print(f"  of which fmi2GetReal alone                           : {r['get_real_us']:.2f} us")
    print(f"  right-hand-side evaluations per simulated second      : {r['n_rhs']:.0f}")


if __name__ == "__main__":
    main()
