"""Co-simulation master: steps a plant FMU and its controller FMU together.

The wiring (which plant outputs the controller measures, which controller outputs drive the
plant) is that of the plant's model: :data:`WIRINGS` holds the five-bar (FiveBarPlant and
FiveBarController) and the RRR arm (RRRSerialPlant and RRRSerialController).

Ordering at each communication point t_k (no one-step delay): read the plant's measured
outputs at t_k, set them as the controller's inputs, read the controller's currents for
t_k (direct feedthrough), set them as the plant's inputs, record, then ``fmi2DoStep`` both
over [t_k, t_k + h].  The same exchange is made in Initialization Mode, so the FMUs start
consistent.

Each FMU is extracted and loaded once per process and its instance is reused across runs
with ``fmi2Reset`` (measured faster than freeing and instantiating again, see ``make
bench``).  The step loop calls fmpy's low-level ``fmi2GetReal``/``fmi2SetReal``/
``fmi2DoStep`` with preallocated ctypes arrays.

A warning status is counted and the run goes on.  An error or fatal status, an exception or
a non-finite exchanged value stops the run with :class:`SimulationError`, which names the
FMU, the time, the status and the FMU's last log messages, and carries the samples recorded
up to then (``partial``).
"""

from __future__ import annotations

import atexit
import ctypes as ct
import hashlib
import math
import os
import shutil
import tempfile
import warnings
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2True,
    fmi2Warning,
)
from fmpy.fmi2 import defaultCallbacks as _fmpy_callbacks

from orchestration.cosim.paths import CONTROLLER_FMU, PLANT_FMU, require

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
CALL_NAMES = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
MEASURED = ("theta11", "theta21", "omega11", "omega21")
CURRENTS = ("i1", "i2")

DEFAULT_RECORD = (
    "plant.theta11", "plant.theta21", "controller.theta11_ref", "controller.theta21_ref",
    "controller.uR1", "controller.uR2", "controller.i1", "controller.i2", "plant.x",
    "plant.y", "controller.x_ref", "controller.y_ref",
)


@dataclass(frozen=True)
class Wiring:
    """The connections of a plant and its controller, by variable name (the same name on
    both sides): ``measured`` plant outputs -> controller inputs, ``commands`` controller
    outputs -> plant inputs; ``record`` is what a run records by default."""

    measured: tuple[str, ...]
    commands: tuple[str, ...]
    record: tuple[str, ...]


FIVEBAR = Wiring(MEASURED, CURRENTS, DEFAULT_RECORD)
RRR = Wiring(
    ("q1", "q2", "q3", "qd1", "qd2", "qd3"), ("tau1", "tau2", "tau3"),
    ("plant.q1", "plant.q2", "plant.q3", "controller.q1_ref", "controller.q2_ref",
     "controller.q3_ref", "controller.tau1", "controller.tau2", "controller.tau3"),
)
# By the plant's modelIdentifier.
WIRINGS = {"FiveBarPlant": FIVEBAR, "RRRSerialPlant": RRR}


class _CosimFmu(ct.Structure):
    _fields_ = [("get_real", ct.c_void_p), ("set_real", ct.c_void_p),
                ("do_step", ct.c_void_p), ("component", ct.c_void_p)]


class _CosimVrs(ct.Structure):
    _PU = ct.POINTER(ct.c_uint)
    _PI = ct.POINTER(ct.c_int)
    _fields_ = [("meas_plant", _PU), ("meas_ctrl", _PU), ("cur_ctrl", _PU),
                ("cur_plant", _PU), ("n_meas", ct.c_size_t), ("n_cmd", ct.c_size_t),
                ("rec_plant", _PU), ("rec_ctrl", _PU),
                ("n_rec_plant", ct.c_size_t), ("n_rec_ctrl", ct.c_size_t),
                ("col_plant", _PI), ("col_ctrl", _PI), ("n_cols", ct.c_size_t)]


_NATIVE_MAX_EXCHANGED = 16  # COSIM_MAX_EXCHANGED of cosim_loop.c


class _CosimResult(ct.Structure):
    _fields_ = [("code", ct.c_int), ("fmu", ct.c_int), ("call", ct.c_int),
                ("status", ct.c_int), ("step", ct.c_long), ("rows", ct.c_long),
                ("warnings", ct.c_long * 2)]


@cache
def _native_loop():
    """The native inner loop (``master_src/cosim_loop.c``), or None if it is not built."""
    from orchestration.cosim.paths import COSIM_LIB

    if not COSIM_LIB.exists():
        warnings.warn(f"{COSIM_LIB} not built (make fmus): using the Python loop",
                      RuntimeWarning, stacklevel=3)
        return None
    lib = ct.CDLL(str(COSIM_LIB))
    lib.cosim_run.restype = ct.c_int
    lib.cosim_run.argtypes = [ct.POINTER(_CosimFmu), ct.POINTER(_CosimFmu),
                              ct.POINTER(_CosimVrs), ct.c_double, ct.c_long, ct.c_long,
                              ct.c_void_p, ct.c_void_p, ct.c_void_p, ct.c_void_p,
                              ct.POINTER(_CosimResult)]
    return lib


class SimulationError(RuntimeError):
    """A run stopped early; ``partial`` holds what was recorded before."""

    def __init__(self, fmu: str, time: float, status: str, cause: str,
                 messages: list[str], partial: Result):
        self.fmu, self.time, self.status, self.cause = fmu, time, status, cause
        self.messages, self.partial = messages, partial
        log = "; ".join(messages[-5:]) if messages else "no log message"
        super().__init__(f"{fmu} at t = {time:.6g} s: {status}: {cause} (last log: {log})")


@dataclass
class Result:
    """Recorded signals of one run: ``time`` and one array per recorded name."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    warnings: dict[str, int] = field(default_factory=dict)
    completed: bool = True
    error: str | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.time if name == "time" else self.signals[name]

    def write_csv(self, path: Path) -> None:
        names = list(self.signals)
        data = np.column_stack([self.time] + [self.signals[n] for n in names])
        header = ",".join(["time"] + names)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


@cache
def _unpacked(path: str) -> tuple[str, object, str]:
    """Extract an FMU once per process: (directory, model description, sha256)."""
    directory = tempfile.mkdtemp(prefix="fivebar-")
    atexit.register(shutil.rmtree, directory, True)
    extract(path, directory)
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return directory, read_model_description(path), digest


def fmu_checksum(path: Path) -> str:
    """SHA-256 of an FMU file (as loaded by this process)."""
    return _unpacked(str(require(path)))[2]


class LoadedFMU:
    """One FMU instance owned by the master, reused across runs."""

    def __init__(self, path: Path, name: str, model_exchange: bool = False):
        """``model_exchange``: instantiate the FMU's Model Exchange interface (``slave`` is
        then an fmpy ``FMU2Model``, integrated by :mod:`orchestration.cosim.me`)."""
        directory, md, digest = _unpacked(str(require(path)))
        self.name, self.path, self.md, self.sha256 = name, Path(path), md, digest
        self.variables = {v.name: v for v in md.modelVariables}
        self.messages: deque[str] = deque(maxlen=20)
        self.warnings = 0
        if model_exchange and md.modelExchange is None:
            raise ValueError(f"{path} has no Model Exchange interface")
        kind, interface = ((FMU2Model, md.modelExchange) if model_exchange
                           else (FMU2Slave, md.coSimulation))
        self.slave = kind(guid=md.guid, unzipDirectory=directory, instanceName=name,
                          modelIdentifier=interface.modelIdentifier)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        callbacks.allocateMemory = _fmpy_callbacks.allocateMemory
        callbacks.freeMemory = _fmpy_callbacks.freeMemory
        self._callbacks = callbacks  # the C side keeps pointers into it
        self.slave.instantiate(callbacks=callbacks)
        self._used = False

    def _log(self, _env, _instance, status, _category, message) -> None:
        text = (message or b"").decode(errors="replace")
        self.messages.append(f"[{STATUS_NAMES[status] if 0 <= status < 6 else status}] {text}")

    def vrs(self, names: Iterable[str]) -> ct.Array:
        try:
            refs = [self.variables[n].valueReference for n in names]
        except KeyError as e:
            raise KeyError(f"{self.name} has no variable {e.args[0]!r}") from None
        return (ct.c_uint * len(refs))(*refs)

    def start(self, parameters: Mapping[str, float]) -> None:
        """Reset if used, set up at t = 0, set the parameters, enter Initialization Mode."""
        if self._used:
            self.slave.reset()
        self._used = True
        self.messages.clear()
        self.warnings = 0
        self.slave.setupExperiment(startTime=0.0)
        reals, ints = {}, {}
        for name, value in parameters.items():
            if name not in self.variables:
                raise KeyError(f"{self.name} has no parameter {name!r}")
            (ints if self.variables[name].type == "Integer" else reals)[name] = value
        if reals:
            self.slave.setReal(list(self.vrs(reals)), [float(v) for v in reals.values()])
        if ints:
            self.slave.setInteger(list(self.vrs(ints)), [int(v) for v in ints.values()])
        self.slave.enterInitializationMode()

    def native(self) -> _CosimFmu:
        """The instance's fmi2 function pointers and handle, for the native loop."""
        dll = self.slave.dll
        return _CosimFmu(ct.cast(dll.fmi2GetReal, ct.c_void_p).value,
                         ct.cast(dll.fmi2SetReal, ct.c_void_p).value,
                         ct.cast(dll.fmi2DoStep, ct.c_void_p).value, self.slave.component)

    def close(self) -> None:
        """Free the instance (the shared library stays loaded for other instances)."""
        self.slave.fmi2FreeInstance(self.slave.component)


def _split(record: Iterable[str]) -> list[tuple[str, str]]:
    out = []
    for name in record:
        fmu, sep, var = name.partition(".")
        if not sep or fmu not in ("plant", "controller"):
            raise ValueError(f"recorded names are 'plant.NAME' or 'controller.NAME': {name!r}")
        out.append((fmu, var))
    return out


class Master:
    """Steps one plant and one controller instance; call :meth:`run` any number of times."""

    def __init__(self, plant_fmu: Path = PLANT_FMU, controller_fmu: Path = CONTROLLER_FMU,
                 fast: bool | None = None, wiring: Wiring | None = None):
        """``fast``: step with the native inner loop (default, unless the environment sets
        FIVEBAR_PYTHON_LOOP=1); both loops give bit-identical records.  ``wiring``: the
        connections, by default those of the plant's model (:data:`WIRINGS`)."""
        self.plant = LoadedFMU(plant_fmu, "plant")
        self.controller = LoadedFMU(controller_fmu, "controller")
        if wiring is None:
            ident = self.plant.md.coSimulation.modelIdentifier
            if ident not in WIRINGS:
                self.close()
                raise ValueError(f"no wiring known for the plant {ident!r}: pass wiring=")
            wiring = WIRINGS[ident]
        self.wiring = wiring
        if fast is None:
            fast = os.environ.get("FIVEBAR_PYTHON_LOOP", "") != "1"
        self.fast = fast and _native_loop() is not None

    def close(self) -> None:
        self.plant.close()
        self.controller.close()

    def run(self, t_end: float, h: float = 1e-3, plant_params: Mapping | None = None,
            controller_params: Mapping | None = None, record: Iterable[str] | None = None,
            output_interval: float | None = None) -> Result:
        """Simulate [0, t_end] at the communication step h; record every
        ``output_interval`` (a multiple of h; default every step) the names of ``record``
        (default: the wiring's)."""
        if not (h > 0 and math.isfinite(h)) or not (t_end >= 0 and math.isfinite(t_end)):
            raise ValueError(f"need h > 0 and t_end >= 0, got h = {h}, t_end = {t_end}")
        n = int(round(t_end / h))
        every = 1 if output_interval is None else int(round(output_interval / h))
        if every < 1 or abs(every * h - (output_interval or h)) > 1e-9 * h:
            raise ValueError(f"output_interval {output_interval} is not a multiple of h = {h}")
        spec = _split(self.wiring.record if record is None else record)
        names = [f"{f}.{v}" for f, v in spec]
        p, c = self.plant, self.controller
        rec_p = [v for f, v in spec if f == "plant"]
        rec_c = [v for f, v in spec if f == "controller"]
        rp_vr, rc_vr = p.vrs(rec_p), c.vrs(rec_c)
        rp_val, rc_val = (ct.c_double * len(rec_p))(), (ct.c_double * len(rec_c))()
        col_p = [i for i, (f, _) in enumerate(spec) if f == "plant"]
        col_c = [i for i, (f, _) in enumerate(spec) if f == "controller"]
        measured, commands = self.wiring.measured, self.wiring.commands
        n_m, n_u = len(measured), len(commands)
        m_p, m_c = p.vrs(measured), c.vrs(measured)
        i_c, i_p = c.vrs(commands), p.vrs(commands)
        meas, cur = (ct.c_double * n_m)(), (ct.c_double * n_u)()
        n_rec = n // every + 1
        times = np.empty(n_rec)
        rows = np.empty((n_rec, len(spec)))
        pc, cc = p.slave.component, c.slave.component
        pget, pset, pstep = p.slave.fmi2GetReal, p.slave.fmi2SetReal, p.slave.fmi2DoStep
        cget, cset, cstep = c.slave.fmi2GetReal, c.slave.fmi2SetReal, c.slave.fmi2DoStep
        who, t, r = p, 0.0, 0
        command_name = "currents" if commands == CURRENTS else "commands"

        def partial(cause: str, status: str) -> SimulationError:
            result = Result(times[:r].copy(), {nm: rows[:r, i].copy() for i, nm in
                                               enumerate(names)},
                            {"plant": p.warnings, "controller": c.warnings}, False, None)
            err = SimulationError(who.name, t, status, cause, list(who.messages), result)
            result.error = str(err)
            return err

        def exchange() -> None:
            """Plant outputs -> controller inputs -> controller outputs -> plant inputs."""
            nonlocal who
            who = p
            pget(pc, m_p, n_m, meas)
            if not all(map(math.isfinite, meas)):
                raise partial(f"non-finite measured state {list(meas)}", "non-finite")
            who = c
            cset(cc, m_c, n_m, meas)
            cget(cc, i_c, n_u, cur)
            if not all(map(math.isfinite, cur)):
                raise partial(f"non-finite {command_name} {list(cur)}", "non-finite")
            who = p
            pset(pc, i_p, n_u, cur)

        try:
            who = p
            p.start(plant_params or {})
            who = c
            c.start(controller_params or {})
            exchange()  # t = 0, in Initialization Mode
            who = p
            p.slave.exitInitializationMode()
            who = c
            c.slave.exitInitializationMode()
            if self.fast and max(n_m, n_u) <= _NATIVE_MAX_EXCHANGED:
                vrs = _CosimVrs(m_p, m_c, i_c, i_p, n_m, n_u, rp_vr, rc_vr, len(rec_p),
                                len(rec_c),
                                (ct.c_int * len(col_p))(*col_p),
                                (ct.c_int * len(col_c))(*col_c), len(spec))
                res = _CosimResult()
                _native_loop().cosim_run(ct.byref(p.native()), ct.byref(c.native()),
                                         ct.byref(vrs), h, n, every, times.ctypes.data,
                                         rows.ctypes.data, ct.addressof(rp_val),
                                         ct.addressof(rc_val), ct.byref(res))
                r = res.rows
                p.warnings += res.warnings[0]
                c.warnings += res.warnings[1]
                if res.code:
                    who = (p, c)[res.fmu]
                    t = res.step * h
                    if res.code == 2:
                        raise partial("non-finite " + ("measured state" if res.fmu == 0
                                                       else command_name), "non-finite")
                    raise partial(f"{CALL_NAMES[res.call]} returned "
                                  f"{STATUS_NAMES[res.status]}", STATUS_NAMES[res.status])
                n = -1  # done: skip the Python loop
            for k in range(n + 1):
                t = k * h
                if k > 0:
                    exchange()
                if k % every == 0:
                    pget(pc, rp_vr, len(rec_p), rp_val)
                    cget(cc, rc_vr, len(rec_c), rc_val)
                    times[r] = t
                    rows[r, col_p] = rp_val
                    rows[r, col_c] = rc_val
                    r += 1
                if k == n:
                    break
                who = p
                if pstep(pc, t, h, fmi2True) == fmi2Warning:
                    p.warnings += 1
                who = c
                if cstep(cc, t, h, fmi2True) == fmi2Warning:
                    c.warnings += 1
        except SimulationError:
            raise
        except FMICallException as e:
            raise partial(f"{e.function} returned {STATUS_NAMES[e.status]}",
                          STATUS_NAMES[e.status]) from e
        except Exception as e:  # noqa: BLE001 (report anything with its context)
            raise partial(f"{type(e).__name__}: {e}", "exception") from e
        return Result(times[:r], {nm: rows[:r, i] for i, nm in enumerate(names)},
                      {"plant": p.warnings, "controller": c.warnings})
