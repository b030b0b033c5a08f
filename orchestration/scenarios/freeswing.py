"""Free swing of the plant FMU: zero motor current, released at the start pose.

With gravity and no torque the linkage falls, passes Type-2 singularities and
flips its elbows; total mechanical energy stays constant, which makes the run
a check of the plant's integration as much as a demonstration.
"""

from __future__ import annotations

import math
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException

from orchestration.cosim.master import LoadedFMU, Result, SimulationError
from orchestration.cosim.output import staged, write_json
from orchestration.cosim.paths import PLANT_FMU, require

RECORDED = ["theta11", "theta12", "theta21", "theta22", "x", "y", "vx", "vy", "phi_norm",
            "E_kin", "E_pot", "type2_measure", "n_rhs"]


def simulate(stop_time: float = 1.0, step: float = 1e-3, start_values: dict | None = None,
             fmu: Path = PLANT_FMU) -> np.ndarray:
    """Run the plant with zero currents and return fmpy's structured result array;
    :class:`SimulationError` (with the FMU's log) if the FMU refuses a call.

    fmpy runs an instance made by :class:`LoadedFMU`, whose logger keeps the FMU's messages:
    fmpy's own ``logger=`` argument installs the callback in its logging proxy's one
    process-wide slot, which outlives the call (a later fmpy run whose FMU logs then called
    the freed callback and crashed the process)."""
    values = {"vx_start": 0.0, "vy_start": 0.0}
    values.update(start_values or {})
    plant = LoadedFMU(require(Path(fmu)), Path(fmu).stem)
    try:
        return fmpy.simulate_fmu(str(plant.path), stop_time=stop_time, step_size=step,
                                 output_interval=step, start_values=values, output=RECORDED,
                                 fmu_instance=plant.slave)
    except FMICallException as e:  # the FMU refused: its own message says why
        t = 0.0 if "DoStep" not in str(e) else math.nan  # fmpy does not say when
        raise SimulationError(plant.name, t, "fmi2Error", str(e), list(plant.messages),
                              Result(np.zeros(0), {})) from None
    finally:
        plant.close()


def summarize(result: np.ndarray) -> dict:
    """Energy drift, constraint residual and solver cost of a free-swing result."""
    energy = result["E_kin"] + result["E_pot"]
    signed = np.sin(result["theta11"] + result["theta12"] + result["theta21"] + result["theta22"])
    crossings = result["time"][1:][np.diff(np.sign(signed)) != 0]
    return {
        "stop_time": float(result["time"][-1]),
        "energy_J": float(energy[0]),
        "energy_drift_J": float(np.max(np.abs(energy - energy[0]))),
        "phi_norm_max_m": float(np.max(result["phi_norm"])),
        "rhs_evaluations": int(result["n_rhs"][-1]),
        "type2_crossings_s": [round(float(t), 4) for t in crossings],
    }


def _joint_curves(result: np.ndarray) -> list[tuple[str, np.ndarray, str]]:
    """(label, values, line style) per joint angle; the left chain's angles join the right
    chain's label where they coincide (the symmetric free swing), drawn dashed."""
    curves = []
    for right, left in (("theta11", "theta21"), ("theta12", "theta22")):
        same = np.max(np.abs(result[right] - result[left])) < 1e-9
        curves.append((f"{right} = {left}" if same else right, result[right], "-"))
        if not same:
            curves.append((left, result[left], "--"))
    return curves


def plot(result: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result["time"]
    crossings = summarize(result)["type2_crossings_s"]
    fig, ax = plt.subplots(2, 2, figsize=(13, 7), sharex=True)
    for label, y, ls in _joint_curves(result):
        ax[0, 0].plot(t, y, ls, label=label)
    ax[0, 0].set(ylabel="joint angle [rad]", title="joint angles")
    still = np.max(np.abs(result["x"])) < 1e-9
    ax[0, 1].plot(t, result["x"], label="x (= 0: the swing is symmetric)" if still else "x")
    ax[0, 1].plot(t, result["y"], label="y")
    ax[0, 1].set(ylabel="end-effector position [m]", title="end-effector coordinates")
    energy = result["E_kin"] + result["E_pot"]
    ax[1, 0].plot(t, energy - energy[0], label="E(t) - E(0)")
    ax[1, 0].set(xlabel="t [s]", ylabel="energy drift [J]", title="energy drift")
    ax[1, 1].semilogy(t, np.maximum(result["phi_norm"], 1e-18), label="|phi(q)| [m]")
    ax[1, 1].semilogy(t, np.maximum(result["type2_measure"], 1e-18),
                      label="Type-2 measure |sin(distal angle)| [-]")
    ax[1, 1].set(xlabel="t [s]", ylabel="residual [m], measure [-]",
                 title="constraint residual and singularity")
    for a in ax.flat:
        for k, tc in enumerate(crossings):
            a.axvline(tc, color="r", ls=":", lw=0.8,
                      label="Type-2 singularity crossed" if k == 0 else None)
        a.grid(True, lw=0.3)
        a.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
    fig.suptitle("FiveBarPlant free swing: zero current, from rest at the start pose, "
                 "nominal parameters (sample 0)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out: Path, stop_time: float = 1.0, step: float = 1e-3,
        start_values: dict | None = None) -> dict:
    """Simulate, write ``freeswing.csv``, ``freeswing.png`` and ``summary.json`` to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    result = simulate(stop_time, step, start_values)
    with staged(out / "freeswing.csv") as tmp:
        fmpy.util.write_csv(str(tmp), result)
    with staged(out / "freeswing.png") as tmp:
        plot(result, tmp)
    summary = summarize(result)
    summary.update({"step_s": step, "start_values": start_values or {},
                    "fmu": str(PLANT_FMU), "fmpy": fmpy.__version__})
    write_json(out / "summary.json", summary)
    return summary
