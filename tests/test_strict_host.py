"""Each FMU alone in a strict host: one that stops at the first status other than fmi2OK,
as the Reference-FMUs' fmusim and FMI4j do.

Every FMU runs 2 s at 1 ms with its default parameters and unconnected inputs (their start
values), reading all its outputs at every communication point; the plant runs its free
swing too, from rest, through the Type-2 singularities: the approaches are logged as
warnings (status fmi2Warning, category logStatusWarning) while every call returns fmi2OK.
With strict_warnings = 1 the same swing stops such a host at the first approach.
"""

from __future__ import annotations

import pytest
from fmi2ctypes import OK, WARNING, Instance, doubles, ints, library, uints

FMUS = ["plant_fmu", "controller_fmu", "rrr_plant_fmu", "rrr_controller_fmu"]
H, T_END = 1e-3, 2.0


class NotOK(Exception):
    """What a strict host does on any status other than fmi2OK: stop."""


def strict_run(fmu, parameters: dict[str, float] | None = None) -> Instance:
    """The host: instantiate, set up, initialize, step to T_END reading every output; any
    non-OK status raises NotOK naming the call and the time."""
    lib = library(str(fmu))
    inst = Instance(lib, "strict")
    if not inst.c:
        raise NotOK("fmi2Instantiate returned NULL")
    outputs = [v for v in lib.md.modelVariables if v.causality == "output"]
    reals = [v.valueReference for v in outputs if v.type == "Real"]
    integers = [v.valueReference for v in outputs if v.type == "Integer"]
    vrs, values = uints(reals), doubles([0.0] * len(reals))
    ivrs, ivalues = uints(integers), ints([0] * len(integers))

    def read(t: float) -> None:
        check("fmi2GetReal", inst.lib.fmi2GetReal(inst.c, vrs, len(reals), values), t)
        check("fmi2GetInteger", inst.lib.fmi2GetInteger(inst.c, ivrs, len(integers), ivalues),
              t)

    def check(what: str, status: int, t: float) -> None:
        if status != OK:
            raise NotOK(f"{what} returned {status} at t = {t:.3f} s: {inst.messages[-3:]}")

    check("fmi2SetupExperiment", inst.lib.fmi2SetupExperiment(inst.c, 0, 0.0, 0.0, 1, T_END),
          0.0)
    if parameters:
        check("fmi2Set*", inst.set_values(parameters), 0.0)
    check("fmi2EnterInitializationMode", inst.lib.fmi2EnterInitializationMode(inst.c), 0.0)
    check("fmi2ExitInitializationMode", inst.lib.fmi2ExitInitializationMode(inst.c), 0.0)
    n = int(round(T_END / H))
    for k in range(n):
        read(k * H)
        check("fmi2DoStep", inst.do_step(k * H, H), k * H)
    read(T_END)
    check("fmi2Terminate", inst.lib.fmi2Terminate(inst.c), T_END)
    inst.final_outputs = list(values[:len(reals)])
    return inst


@pytest.mark.parametrize("fmu", FMUS)
def test_each_fmu_alone_runs_2_s_in_a_host_that_stops_at_any_non_ok_status(fmu, request):
    inst = strict_run(request.getfixturevalue(fmu))
    assert not inst.errors()
    assert any(v != 0.0 for v in inst.final_outputs)
    inst.free()


def test_free_swing_runs_to_the_end_in_a_strict_host_and_logs_its_warnings(plant_fmu):
    inst = strict_run(plant_fmu, {"vx_start": 0.0})
    warned = [m for s, c, m in inst.messages
              if s == WARNING and c == "logStatusWarning" and "Type-2" in m]
    assert len(warned) >= 3, warned  # the swing passes Type-2 singularities (first 0.091 s)
    assert "t = 0.08" in warned[0]
    inst.free()


def test_strict_warnings_stops_the_strict_host_at_the_first_type2_approach(plant_fmu):
    with pytest.raises(NotOK, match=r"fmi2DoStep returned 1 at t = 0\.0(8|9)"):
        strict_run(plant_fmu, {"vx_start": 0.0, "strict_warnings": 1})
