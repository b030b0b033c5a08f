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

A warning the FMU logs (status fmi2Warning, through the FMI logger: the FMUs log warnings
but return fmi2OK unless their ``strict_warnings`` parameter is 1) is counted and the run
goes on.  An error or fatal status, an exception or
a non-finite exchanged value stops the run with :class:`SimulationError`, which names the
FMU, the time, the status and the FMU's last log messages, and carries the samples recorded
up to then (``partial``).

FMI 3.0 FMUs (``fmus/fmi3``) are run the same way, chosen from the FMU's ``fmiVersion``:
fmpy's ``FMU3Slave``, the fmi3 functions of the same roles (``fmi3GetFloat64``,
``fmi3SetFloat64``, ``fmi3DoStep``; ``fmi3EnterInitializationMode`` carries the start time),
in the same order, so a closed loop of FMI 3.0 FMUs records the same bits as the FMI 2.0
one.  Parameters keep their FMI 2.0 names: an element ``K.b[3]`` of an FMI 3.0 array is set
with the whole array (the other elements at their start values).
"""

from __future__ import annotations

import ctypes as ct
import hashlib
import math
import multiprocessing.util
import os
import shutil
import tempfile
import time
import warnings
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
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
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from orchestration.cosim.paths import CONTROLLER_FMU, PLANT_FMU, require

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
CALL_NAMES = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
CALL_NAMES_FMI3 = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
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
                ("do_step", ct.c_void_p), ("component", ct.c_void_p),
                ("reset", ct.c_void_p), ("setup_experiment", ct.c_void_p),
                ("set_integer", ct.c_void_p), ("enter_init", ct.c_void_p),
                ("exit_init", ct.c_void_p), ("fmi_version", ct.c_int)]


class _CosimParams(ct.Structure):
    _fields_ = [("real_vr", ct.POINTER(ct.c_uint)), ("real_val", ct.POINTER(ct.c_double)),
                ("real_off", ct.POINTER(ct.c_long)), ("int_vr", ct.POINTER(ct.c_uint)),
                ("int_val", ct.POINTER(ct.c_int)), ("int_off", ct.POINTER(ct.c_long))]


class _CosimVrs(ct.Structure):
    _PU = ct.POINTER(ct.c_uint)
    _PI = ct.POINTER(ct.c_int)
    _fields_ = [("meas_plant", _PU), ("meas_ctrl", _PU), ("cur_ctrl", _PU),
                ("cur_plant", _PU), ("n_meas", ct.c_size_t), ("n_cmd", ct.c_size_t),
                ("rec_plant", _PU), ("rec_ctrl", _PU),
                ("n_rec_plant", ct.c_size_t), ("n_rec_ctrl", ct.c_size_t),
                ("col_plant", _PI), ("col_ctrl", _PI), ("n_cols", ct.c_size_t),
                ("rec_plant_early", ct.c_int)]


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
    lib.cosim_batch.restype = ct.c_long
    lib.cosim_batch.argtypes = [ct.POINTER(_CosimFmu), ct.POINTER(_CosimFmu),
                                ct.POINTER(_CosimVrs), ct.POINTER(_CosimParams),
                                ct.POINTER(_CosimParams), ct.c_long, ct.c_double, ct.c_long,
                                ct.c_long, ct.c_void_p, ct.c_void_p, ct.c_void_p, ct.c_void_p,
                                ct.POINTER(ct.c_long), ct.POINTER(_CosimResult)]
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


EXTRACT_PREFIX = "fivebar-"


def _remove_stale_extractions() -> None:
    """Remove the extraction directories of processes that no longer exist (a worker killed
    by a signal runs no finalizer): ``fivebar-<pid>-*`` in the temp folder."""
    root = Path(tempfile.gettempdir())
    for d in root.glob(f"{EXTRACT_PREFIX}[0-9]*-*"):
        pid = d.name[len(EXTRACT_PREFIX):].split("-", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except OSError:  # alive, another user's
            pass


@cache
def _unpacked(path: str) -> tuple[str, object, str]:
    """Extract an FMU once per process: (directory, model description, sha256).

    The directory (``fivebar-<pid>-*`` in the temp folder) is removed when the process
    exits, also in the worker processes of a pool (a ``multiprocessing`` finalizer: pool
    workers leave through ``os._exit`` and run no ``atexit`` handler, but they do run these;
    a forked child drops its parent's).  Directories left by processes that were killed are
    removed at the next extraction."""
    _remove_stale_extractions()
    directory = tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-")
    multiprocessing.util.Finalize(None, shutil.rmtree, args=(directory, True),
                                  exitpriority=100)
    extract(path, directory)
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return directory, read_model_description(path), digest


def _array_elements(md) -> dict[str, tuple[str, int]]:
    """FMI 3.0: ``{"K.b[3]": ("K.b", 3), ...}`` for every array variable of ``md``."""
    out = {}
    for v in md.modelVariables:
        if v.dimensions:
            n = int(v.dimensions[0].start)
            out.update({f"{v.name}[{i}]": (v.name, i) for i in range(n)})
    return out


@cache
def scalar_variables(path: Path | str) -> dict[str, object]:
    """name -> model variable of an FMU's description, with FMI 3.0 arrays given as their
    FMI 2.0 scalars (``K.b`` of 9 values as ``K.b[0]`` ... ``K.b[8]``, each with its own
    start value), so that a caller reads either version by the same names."""
    import copy

    out = {}
    for v in read_model_description(str(path)).modelVariables:
        if not v.dimensions:
            out[v.name] = v
            continue
        starts = str(v.start).split() if v.start is not None else None
        for i in range(int(v.dimensions[0].start)):
            e = copy.copy(v)
            e.name, e.dimensions = f"{v.name}[{i}]", []
            e.start = starts[i] if starts else None
            out[e.name] = e
    return out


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
        self.fmi3 = md.fmiVersion.startswith("3")
        # FMI 3.0 arrays: the element names of the FMI 2.0 FMUs -> (array name, index)
        self.elements = _array_elements(md) if self.fmi3 else {}
        self._used = False
        self._native: _CosimFmu | None = None
        self._vrs: dict[tuple[str, ...], ct.Array] = {}
        # (current run, warnings per run) while Master.run_batch runs, else None
        self.batch: tuple[ct.c_long, list[int]] | None = None
        if self.fmi3:
            self.slave = FMU3Slave(guid=md.guid, unzipDirectory=directory, instanceName=name,
                                   modelIdentifier=md.coSimulation.modelIdentifier)
            self.slave.instantiate(logMessage=self._log3)
            return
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

    def _log(self, _env, _instance, status, _category, message) -> None:
        text = (message or b"").decode(errors="replace")
        if status == fmi2Warning:
            if self.batch is None:
                self.warnings += 1
            else:  # inside Master.run_batch: the run being made is batch[0].value
                self.batch[1][self.batch[0].value] += 1
        self.messages.append(f"[{STATUS_NAMES[status] if 0 <= status < 6 else status}] {text}")

    def _log3(self, env, status, category, message) -> None:
        """The FMI 3.0 log-message callback: as :meth:`_log`."""
        self._log(env, None, status, category, message)

    def vrs(self, names: Iterable[str]) -> ct.Array:
        """The value references of ``names`` as a C array (made once per tuple of names;
        the callers only read it)."""
        key = tuple(names)
        cached = self._vrs.get(key)
        if cached is None:
            try:
                refs = [self.variables[n].valueReference for n in key]
            except KeyError as e:
                raise KeyError(f"{self.name} has no variable {e.args[0]!r}") from None
            cached = self._vrs[key] = (ct.c_uint * len(refs))(*refs)
        return cached

    def split_parameters(self, parameters: Mapping[str, float]) -> tuple[dict, dict]:
        """``(reals, ints)``: the parameters by type; KeyError for an unknown name."""
        reals, ints = {}, {}
        for name, value in parameters.items():
            var = self.variables.get(name)
            if var is None and name in self.elements:
                var = self.variables[self.elements[name][0]]
            if var is None:
                raise KeyError(f"{self.name} has no parameter {name!r}")
            (ints if var.type in ("Integer", "Int32") else reals)[name] = value
        return reals, ints

    def _with_arrays(self, values: Mapping[str, float]) -> tuple[list[int], list[float]]:
        """FMI 3.0: the value references and values to set for ``values`` (by name), an
        array element's array whole, its other elements at their start values."""
        vrs, out, arrays = [], [], {}
        for name, value in values.items():
            if name in self.variables:
                vrs.append(self.variables[name].valueReference)
                out.append(value)
                continue
            base, index = self.elements[name]
            if base not in arrays:
                arrays[base] = [float(x) for x in str(self.variables[base].start).split()]
            arrays[base][index] = value
        for base, elements in arrays.items():
            vrs.append(self.variables[base].valueReference)
            out += elements
        return vrs, out

    def get_reals(self, names: Iterable[str]) -> list[float]:
        """The current values of the Real (FMI 3.0: Float64) variables ``names``."""
        vrs = list(self.vrs(names))
        return self.slave.getFloat64(vrs) if self.fmi3 else self.slave.getReal(vrs)

    def scalar_parameters(self, parameters: Mapping[str, float]) -> bool:
        """True when no name of ``parameters`` is an element of an FMI 3.0 array (the
        native batch sets scalars only)."""
        return not any(name in self.elements for name in parameters)

    def batch_parameters(self, runs: Sequence[Mapping[str, float]]) -> tuple[_CosimParams, list]:
        """The parameters of many runs as the native batch takes them (and the arrays that
        must stay alive while it runs)."""
        rv, rx, ro, iv, ix, io = [], [], [0], [], [], [0]
        for parameters in runs:
            reals, ints = self.split_parameters(parameters)
            rv += [self.variables[n].valueReference for n in reals]
            rx += [float(x) for x in reals.values()]
            iv += [self.variables[n].valueReference for n in ints]
            ix += [int(x) for x in ints.values()]
            ro.append(len(rv))
            io.append(len(iv))
        keep = [(ct.c_uint * len(rv))(*rv), (ct.c_double * len(rx))(*rx),
                (ct.c_long * len(ro))(*ro), (ct.c_uint * len(iv))(*iv),
                (ct.c_int * len(ix))(*ix), (ct.c_long * len(io))(*io)]
        return _CosimParams(*keep), keep

    def start(self, parameters: Mapping[str, float]) -> None:
        """Reset if used, set up at t = 0, set the parameters, enter Initialization Mode."""
        if self._used:
            self.slave.reset()
        self._used = True
        self.messages.clear()
        self.warnings = 0
        if self.fmi3:
            reals, ints = self.split_parameters(parameters)
            if reals:
                vrs, values = self._with_arrays(reals)
                self.slave.setFloat64(vrs, [float(v) for v in values])
            if ints:
                vrs, values = self._with_arrays(ints)
                self.slave.setInt32(vrs, [int(v) for v in values])
            self.slave.enterInitializationMode(startTime=0.0)
            return
        self.slave.setupExperiment(startTime=0.0)
        reals, ints = self.split_parameters(parameters)
        if reals:
            self.slave.setReal(list(self.vrs(reals)), [float(v) for v in reals.values()])
        if ints:
            self.slave.setInteger(list(self.vrs(ints)), [int(v) for v in ints.values()])
        self.slave.enterInitializationMode()

    def input_independent(self, names: Iterable[str]) -> bool:
        """True if none of ``names`` can change when an input is set: parameters, and
        outputs whose declared dependencies (ModelStructure) hold no input."""
        deps = {u.variable.name: u.dependencies for u in self.md.outputs}
        for name in names:
            v = self.variables[name]
            if v.causality == "parameter":
                continue
            d = deps.get(name)
            if d is None or any(x.causality == "input" for x in d):
                return False
        return True

    def native(self) -> _CosimFmu:
        """The instance's function pointers and handle, for the native loop (FMI 3.0: the
        fmi3 functions of the same roles, see ``master_src/cosim_loop.c``); the pointers
        are looked up once, the handle is the current one."""
        if self._native is None:
            self._native = self._native_functions()
        self._native.component = self.slave.component
        return self._native

    def _native_functions(self) -> _CosimFmu:
        dll = self.slave.dll

        def fn(name: str) -> int:
            return ct.cast(getattr(dll, name), ct.c_void_p).value

        if self.fmi3:
            return _CosimFmu(fn("fmi3GetFloat64"), fn("fmi3SetFloat64"), fn("fmi3DoStep"),
                             self.slave.component, fn("fmi3Reset"),
                             fn("fmi3EnterInitializationMode"), fn("fmi3SetInt32"), None,
                             fn("fmi3ExitInitializationMode"), 3)
        return _CosimFmu(fn("fmi2GetReal"), fn("fmi2SetReal"), fn("fmi2DoStep"),
                         self.slave.component, fn("fmi2Reset"), fn("fmi2SetupExperiment"),
                         fn("fmi2SetInteger"), fn("fmi2EnterInitializationMode"),
                         fn("fmi2ExitInitializationMode"), 2)

    def raw_calls(self) -> tuple:
        """``(get, set, step)``: the instance's get/set of Reals and its step, called as
        fmi2GetReal(c, vr, n, values), fmi2SetReal(...), fmi2DoStep(c, t, h, noSet) (FMI
        3.0: fmi3GetFloat64, fmi3SetFloat64 and fmi3DoStep behind the same signatures)."""
        s = self.slave
        if not self.fmi3:
            return s.fmi2GetReal, s.fmi2SetReal, s.fmi2DoStep
        flags = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        refs = [ct.byref(f) for f in flags]

        def get(c, vr, n, values):
            return s.fmi3GetFloat64(c, vr, n, values, n)

        def set_(c, vr, n, values):
            return s.fmi3SetFloat64(c, vr, n, values, n)

        def step(c, t, h, no_set):
            return s.fmi3DoStep(c, t, h, no_set, *refs)

        return get, set_, step

    def close(self) -> None:
        """Free the instance (the shared library stays loaded for other instances)."""
        if self.fmi3:
            self.slave.fmi3FreeInstance(self.slave.component)
        else:
            self.slave.fmi2FreeInstance(self.slave.component)


def _steps(t_end: float, h: float, output_interval: float | None) -> tuple[int, int]:
    """``(n, every)``: the number of steps of [0, t_end] at h (:func:`steps_of`), and the
    steps between records."""
    if not (h > 0 and math.isfinite(h)) or not (t_end >= 0 and math.isfinite(t_end)):
        raise ValueError(f"need h > 0 and t_end >= 0, got h = {h}, t_end = {t_end}")
    n = steps_of(t_end, h)
    every = 1 if output_interval is None else int(round(output_interval / h))
    if every < 1 or abs(every * h - (output_interval or h)) > 1e-9 * h:
        raise ValueError(f"output_interval {output_interval} is not a multiple of h = {h}")
    return n, every


def _check_record_size(n: int, every: int, n_signals: int, t_end: float, h: float,
                       runs: int = 1) -> None:
    """Refuse (ValueError) a record of ``runs`` runs above :data:`MAX_RECORD_MIB` (or
    FIVEBAR_MAX_RECORD_MIB) before anything is allocated, naming an interval that fits."""
    limit = float(os.environ.get("FIVEBAR_MAX_RECORD_MIB", MAX_RECORD_MIB))
    need = runs * (n // every + 1) * (n_signals + 1) * 8 / 2**20
    if need > limit:
        fit = math.ceil(need / limit) * every
        what = f"{runs} runs of " if runs > 1 else ""
        raise ValueError(f"recording {what}{n_signals} signals every {every * h:g} s over "
                         f"{t_end:g} s needs {need:.0f} MiB, above the limit of "
                         f"{limit:.0f} MiB (FIVEBAR_MAX_RECORD_MIB): record less, or "
                         f"every {fit * h:g} s (output_interval)")


def _columns(spec: list[tuple[str, str]]) -> tuple[list[str], list[str], list[int], list[int]]:
    """The recorded plant and controller variables and their columns in a record row."""
    rec_p = [v for f, v in spec if f == "plant"]
    rec_c = [v for f, v in spec if f == "controller"]
    col_p = [i for i, (f, _) in enumerate(spec) if f == "plant"]
    col_c = [i for i, (f, _) in enumerate(spec) if f == "controller"]
    return rec_p, rec_c, col_p, col_c


def _split(record: Iterable[str]) -> list[tuple[str, str]]:
    out = []
    for name in record:
        fmu, sep, var = name.partition(".")
        if not sep or fmu not in ("plant", "controller"):
            raise ValueError(f"recorded names are 'plant.NAME' or 'controller.NAME': {name!r}")
        out.append((fmu, var))
    return out


# The recording limit of :meth:`Master.run`: the samples it would record (times and
# values, 8 bytes each) are refused above this many MiB (FIVEBAR_MAX_RECORD_MIB overrides).
MAX_RECORD_MIB = 1024.0


def check_wiring(plant: LoadedFMU, controller: LoadedFMU, wiring: Wiring) -> None:
    """Every plant input is driven by a controller output and every controller input by a
    plant output, by the names of ``wiring``; each name exists on both sides with those
    causalities.  Raises ValueError naming what is missing or wrong."""
    problems = []
    for side, fmu, names, causality in (
            ("measured", plant, wiring.measured, "output"),
            ("measured", controller, wiring.measured, "input"),
            ("commands", controller, wiring.commands, "output"),
            ("commands", plant, wiring.commands, "input")):
        wrong = [n for n in names if n not in fmu.variables or
                 fmu.variables[n].causality != causality]
        if wrong:
            problems.append(f"{side} {wrong} are not {causality}s of the {fmu.name} "
                            f"({fmu.md.coSimulation.modelIdentifier})")
    for fmu, names, by in ((plant, wiring.commands, "controller"),
                           (controller, wiring.measured, "plant")):
        unwired = [v.name for v in fmu.md.modelVariables
                   if v.causality == "input" and v.name not in names]
        if unwired:
            problems.append(f"the {fmu.name} inputs {unwired} are not wired to {by} outputs")
    if problems:
        raise ValueError("incomplete or wrong wiring: " + "; ".join(problems))


def steps_of(t_end: float, h: float) -> int:
    """The number of communication steps h in [0, t_end].  t_end must be a multiple of h up
    to rounding (1e-9 of a step): the master neither rounds nor shortens a last step, it
    refuses (ValueError naming the two nearest multiples)."""
    x = t_end / h
    n = int(round(x))
    if abs(x - n) > 1e-9 * max(1.0, x):
        lo, hi = math.floor(x) * h, math.ceil(x) * h
        raise ValueError(f"t_end = {t_end!r} is not a multiple of the communication step "
                         f"h = {h!r} (nearest: {lo:.12g} or {hi:.12g})")
    return n


class _Run:
    """One run of a :class:`Master`: its record, where it is (``t``, rows ``r``, the FMU
    called last, ``who``) and the steps that make it (Initialization Mode and the exchange
    of t = 0, then the native or the Python loop); :meth:`error` makes the
    :class:`SimulationError` of a failure with the rows recorded so far."""

    def __init__(self, master: Master, spec: list[tuple[str, str]], n_rows: int):
        p, c = self.p, self.c = master.plant, master.controller
        self.names = [f"{f}.{v}" for f, v in spec]
        self.rec_p, self.rec_c, self.col_p, self.col_c = _columns(spec)
        measured, commands = master.wiring.measured, master.wiring.commands
        self.m_p, self.m_c = p.vrs(measured), c.vrs(measured)
        self.i_c, self.i_p = c.vrs(commands), p.vrs(commands)
        self.meas = (ct.c_double * len(measured))()
        self.cur = (ct.c_double * len(commands))()
        self.command_name = "currents" if commands == CURRENTS else "commands"
        self.times = np.empty(n_rows)
        self.rows = np.empty((n_rows, len(spec)))
        self.who, self.t, self.r = p, 0.0, 0

    def error(self, cause: str, status: str) -> SimulationError:
        """The failure of this run at ``t`` in ``who``, with the rows recorded so far."""
        p, c, r = self.p, self.c, self.r
        result = Result(self.times[:r].copy(),
                        {nm: self.rows[:r, i].copy() for i, nm in enumerate(self.names)},
                        {"plant": p.warnings, "controller": c.warnings}, False, None)
        err = SimulationError(self.who.name, self.t, status, cause, list(self.who.messages),
                              result)
        result.error = str(err)
        return err

    def result(self) -> Result:
        r = self.r
        return Result(self.times[:r], {nm: self.rows[:r, i] for i, nm in enumerate(self.names)},
                      {"plant": self.p.warnings, "controller": self.c.warnings})

    def exchange(self, pget, cget, cset, pset) -> None:
        """Plant outputs -> controller inputs -> controller outputs -> plant inputs."""
        p, c, meas, cur = self.p, self.c, self.meas, self.cur
        self.who = p
        pget(p.slave.component, self.m_p, len(meas), meas)
        if not all(map(math.isfinite, meas)):
            raise self.error(f"non-finite measured state {list(meas)}", "non-finite")
        self.who = c
        cset(c.slave.component, self.m_c, len(meas), meas)
        cget(c.slave.component, self.i_c, len(cur), cur)
        if not all(map(math.isfinite, cur)):
            raise self.error(f"non-finite {self.command_name} {list(cur)}", "non-finite")
        self.who = p
        pset(p.slave.component, self.i_p, len(cur), cur)

    def initialize(self, plant_params: Mapping, ctrl_params: Mapping) -> None:
        """Both FMUs into Initialization Mode with their parameters, the exchange of t = 0,
        and out of it."""
        p, c = self.p, self.c
        self.who = p
        p.start(plant_params)
        self.who = c
        c.start(ctrl_params)
        (pget, pset, _), (cget, cset, _) = p.raw_calls(), c.raw_calls()
        self.exchange(pget, cget, cset, pset)
        self.who = p
        p.slave.exitInitializationMode()
        self.who = c
        c.slave.exitInitializationMode()

    def native_loop(self, vrs: _CosimVrs, h: float, n: int, every: int) -> None:
        """Steps 0 .. n in the native inner loop (``master_src/cosim_loop.c``)."""
        p, c = self.p, self.c
        rp_val = (ct.c_double * len(self.rec_p))()
        rc_val = (ct.c_double * len(self.rec_c))()
        res = _CosimResult()
        _native_loop().cosim_run(ct.byref(p.native()), ct.byref(c.native()), ct.byref(vrs),
                                 h, n, every, self.times.ctypes.data, self.rows.ctypes.data,
                                 ct.addressof(rp_val), ct.addressof(rc_val), ct.byref(res))
        self.r = res.rows
        if res.code == 3:  # COSIM_BAD_ARGUMENT: nothing was called
            raise RuntimeError(f"the native loop refused its arguments (h = {h}, n = {n}, "
                               f"every = {every})")
        if res.code:
            self.who = (p, c)[res.fmu]
            self.t = res.step * h
            if res.code == 2:
                raise self.error("non-finite " + ("measured state" if res.fmu == 0
                                                  else self.command_name), "non-finite")
            names = CALL_NAMES_FMI3 if self.who.fmi3 else CALL_NAMES
            raise self.error(f"{names[res.call]} returned {STATUS_NAMES[res.status]}",
                             STATUS_NAMES[res.status])

    def python_loop(self, h: float, n: int, every: int) -> None:
        """Steps 0 .. n in Python, the same calls in the same order as the native loop."""
        p, c = self.p, self.c
        pc, cc = p.slave.component, c.slave.component
        pget, pset, pstep = p.raw_calls()
        cget, cset, cstep = c.raw_calls()
        rp_vr, rc_vr = p.vrs(self.rec_p), c.vrs(self.rec_c)
        rp_val = (ct.c_double * len(self.rec_p))()
        rc_val = (ct.c_double * len(self.rec_c))()
        for k in range(n + 1):
            self.t = t = k * h
            if k > 0:
                self.exchange(pget, cget, cset, pset)
            if k % every == 0:
                pget(pc, rp_vr, len(self.rec_p), rp_val)
                cget(cc, rc_vr, len(self.rec_c), rc_val)
                self.times[self.r] = t
                self.rows[self.r, self.col_p] = rp_val
                self.rows[self.r, self.col_c] = rc_val
                self.r += 1
            if k == n:
                break
            self.who = p
            pstep(pc, t, h, fmi2True)
            self.who = c
            cstep(cc, t, h, fmi2True)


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
        try:
            check_wiring(self.plant, self.controller, wiring)
        except ValueError:
            self.close()
            raise
        self.wiring = wiring
        self._vrs_cache: dict[tuple, _CosimVrs] = {}
        if fast is None:
            fast = os.environ.get("FIVEBAR_PYTHON_LOOP", "") != "1"
        self.fast = fast and _native_loop() is not None

    def close(self) -> None:
        self.plant.close()
        self.controller.close()

    def _native_vrs(self, spec: list[tuple[str, str]]) -> _CosimVrs:
        """The value references of the native loop for the wiring and the record ``spec``
        (the arrays are kept alive by the structure's ``_keep``); made once per record."""
        key = (self.wiring, tuple(spec))
        if key not in self._vrs_cache:
            self._vrs_cache[key] = self._make_native_vrs(spec)
        return self._vrs_cache[key]

    def _make_native_vrs(self, spec: list[tuple[str, str]]) -> _CosimVrs:
        p, c = self.plant, self.controller
        rec_p, rec_c, col_p, col_c = _columns(spec)
        measured, commands = self.wiring.measured, self.wiring.commands
        keep = [p.vrs(measured), c.vrs(measured), c.vrs(commands), p.vrs(commands),
                p.vrs(rec_p), c.vrs(rec_c), (ct.c_int * len(col_p))(*col_p),
                (ct.c_int * len(col_c))(*col_c)]
        vrs = _CosimVrs(keep[0], keep[1], keep[2], keep[3], len(measured), len(commands),
                        keep[4], keep[5], len(rec_p), len(rec_c), keep[6], keep[7], len(spec),
                        int(p.input_independent(rec_p)))
        vrs._keep = keep
        return vrs

    def run_batch(self, t_end: float, jobs: Sequence[tuple[Mapping, Mapping]],
                  h: float = 1e-3, record: Iterable[str] | None = None,
                  output_interval: float | None = None) -> list[Result | SimulationError]:
        """Many runs of :meth:`run` (one ``(plant_params, controller_params)`` pair each, the
        same t_end, h, record and output interval) in one call of the native loop, with no
        Python between the runs: the same calls in the same order as :meth:`run` makes for
        each, so each result equals :meth:`run`'s bit for bit.  A run that fails gives its
        :class:`SimulationError` (made by running that job again with :meth:`run`, which
        also collects its log) in its place, and the others go on.  Without the native loop
        the runs are made one by one with :meth:`run`.

        ``last_batch_seconds`` is then ``(total, native)``: the wall time of the call and
        the part of it spent in the native loop (the FMUs' own work), for ``make bench``."""
        t_call = time.perf_counter()
        n, every = _steps(t_end, h, output_interval)
        spec = _split(self.wiring.record if record is None else record)
        _check_record_size(n, every, len(spec), t_end, h, max(1, len(jobs)))
        names = [f"{f}.{v}" for f, v in spec]
        jobs = [(dict(pp or {}), dict(cp or {})) for pp, cp in jobs]
        p, c = self.plant, self.controller
        if not jobs:
            return []
        if not self.fast or max(len(self.wiring.measured),
                                len(self.wiring.commands)) > _NATIVE_MAX_EXCHANGED or not all(
                p.scalar_parameters(pp) and c.scalar_parameters(cp) for pp, cp in jobs):
            return [self._run_or_error(t_end, h, pp, cp, record, output_interval)
                    for pp, cp in jobs]
        pp, keep_p = p.batch_parameters([j[0] for j in jobs])
        cp, keep_c = c.batch_parameters([j[1] for j in jobs])
        rec_p, rec_c, _, _ = _columns(spec)
        vrs = self._native_vrs(spec)
        n_rows = n // every + 1
        times = np.empty((len(jobs), n_rows))
        rows = np.empty((len(jobs), n_rows, len(spec)))
        rp_val, rc_val = (ct.c_double * len(rec_p))(), (ct.c_double * len(rec_c))()
        res = (_CosimResult * len(jobs))()
        p.messages.clear()
        c.messages.clear()
        current = ct.c_long(0)
        p.batch, c.batch = (current, [0] * len(jobs)), (current, [0] * len(jobs))
        t_native = time.perf_counter()
        try:
            failed = _native_loop().cosim_batch(ct.byref(p.native()), ct.byref(c.native()),
                                                ct.byref(vrs), ct.byref(pp), ct.byref(cp),
                                                len(jobs), h, n, every, times.ctypes.data,
                                                rows.ctypes.data, ct.addressof(rp_val),
                                                ct.addressof(rc_val), ct.byref(current), res)
        finally:
            t_native = time.perf_counter() - t_native
            warned = {"plant": p.batch[1], "controller": c.batch[1]}
            p.batch = c.batch = None
        del keep_p, keep_c
        p._used = c._used = True
        if failed < 0:
            raise ValueError(f"the native batch refused its arguments (h = {h}, n = {n}, "
                             f"every = {every}, {len(jobs)} runs)")
        out: list[Result | SimulationError] = []
        for r, (plant_params, ctrl_params) in enumerate(jobs):
            if res[r].code == 0:
                out.append(Result(times[r], {nm: rows[r, :, i] for i, nm in enumerate(names)},
                                  {"plant": warned["plant"][r],
                                   "controller": warned["controller"][r]}))
                continue
            err = self._run_or_error(t_end, h, plant_params, ctrl_params, record,
                                     output_interval)
            if not isinstance(err, SimulationError):
                raise RuntimeError(f"run {r} of the batch failed (code {res[r].code}) but "
                                   "succeeded alone: the runs are not independent")
            out.append(err)
        self.last_batch_seconds = (time.perf_counter() - t_call, t_native)
        return out

    def _run_or_error(self, t_end, h, plant_params, ctrl_params, record,
                      output_interval) -> Result | SimulationError:
        try:
            return self.run(t_end, h, plant_params, ctrl_params, record, output_interval)
        except SimulationError as e:
            return e

    def run(self, t_end: float, h: float = 1e-3, plant_params: Mapping | None = None,
            controller_params: Mapping | None = None, record: Iterable[str] | None = None,
            output_interval: float | None = None) -> Result:
        """Simulate [0, t_end] at the communication step h; record every
        ``output_interval`` (a multiple of h; default every step) the names of ``record``
        (default: the wiring's).

        ``t_end`` must be a multiple of ``h`` (up to rounding, :func:`steps_of`): a run is
        never silently rounded or shortened.  The record is preallocated; above
        :data:`MAX_RECORD_MIB` (1 GiB) of samples the run is refused before it starts, with
        the smallest ``output_interval`` that fits (ValueError)."""
        n, every = _steps(t_end, h, output_interval)
        spec = _split(self.wiring.record if record is None else record)
        _check_record_size(n, every, len(spec), t_end, h)
        run = _Run(self, spec, n // every + 1)
        try:
            run.initialize(plant_params or {}, controller_params or {})
            if self.fast and max(len(self.wiring.measured),
                                 len(self.wiring.commands)) <= _NATIVE_MAX_EXCHANGED:
                run.native_loop(self._native_vrs(spec), h, n, every)
            else:
                run.python_loop(h, n, every)
        except SimulationError:
            raise
        except FMICallException as e:
            raise run.error(f"{e.function} returned {STATUS_NAMES[e.status]}",
                            STATUS_NAMES[e.status]) from e
        except Exception as e:  # noqa: BLE001 (report anything with its context)
            raise run.error(f"{type(e).__name__}: {e}", "exception") from e
        return run.result()
