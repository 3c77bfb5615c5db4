"""runtime_c/fmu/ (fmu_instance.c, fmu_fmi2.c, fmu_fmi3.c): the FMI behaviour of both FMUs.

The state machine, refusals with a logged reason (NaN values, calls out of order, bad step
sizes, bad arguments, NULL pointers), sub-stepping, logging, and several instances per process
(canBeInstantiatedOnlyOncePerProcess="false"): up to the spec's `instances` from one loaded copy
of the binary, each with its own set of the pool of OSQP workspaces and each equal to its run
alone; one more is refused with a logged reason.
"""

from __future__ import annotations

import ctypes
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from models.walkerx.controller import controller_spec
from sim.controller import SensorReading
from sim.fmu_controller import FmuController, FmuControllerError

GOLDEN = Path(__file__).resolve().parent / "golden"
ERROR, WARNING = 3, 1


@pytest.fixture(scope="module")
def readings():
    g = np.load(GOLDEN / "closed_loop_inputs.npz")
    return [SensorReading(g["t"][k], g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k]) for k in range(20)]


@pytest.fixture
def make(fmus):
    made = []

    def _make(fmi: int, **kw) -> FmuController:
        c = FmuController(controller_spec(), fmus[fmi], fmi=fmi, **kw)
        made.append(c)
        return c

    yield _make
    for c in made:
        c.close()


def _vr(c: FmuController, name: str) -> int:
    return next(v.valueReference for v in c.md.modelVariables if v.name == name)


def _get(c: FmuController, names: list[str]) -> list[float]:
    vrs = [_vr(c, n) for n in names]
    return c._slave.getReal(vrs) if c.fmi == 2 else c._slave.getFloat64(vrs)


def _set(c: FmuController, names: list[str], values: list[float]) -> None:
    vrs = [_vr(c, n) for n in names]
    (c._slave.setReal if c.fmi == 2 else c._slave.setFloat64)(vrs, values)


def _do_step(c: FmuController, t: float, h: float) -> None:
    c._slave.doStep(t, h)


def _last_error(c: FmuController) -> str:
    return next(m for m in reversed(c.messages) if m.startswith(f"[{ERROR}]"))


@pytest.fixture(scope="module")
def golden_readings():
    g = dict(np.load(GOLDEN / "closed_loop_inputs.npz"))  # NpzFile decompresses on every access
    return [SensorReading(g["t"][k], g["q"][k], g["dq"][k], g["tau"][k], g["wrench"][k]) for k in range(len(g["t"]))]


def _unzipped(fmus, fmi: int, folder: Path) -> Path:
    zipfile.ZipFile(fmus[fmi]).extractall(folder)
    return folder


def _run(c: FmuController, readings) -> np.ndarray:
    """y and the statuses of each step, from an initialisation with the first reading."""
    c.reset(readings[0])
    rows = []
    for r in readings:
        c.step(r)
        rows.append(np.concatenate([c.last["y"], [c.last["status"]], c.last["qp_status"]]))
    return np.array(rows)


TWO_TICKS = 300


@pytest.mark.parametrize("fmi", [2, 3])
def test_two_instances_of_one_binary_step_interleaved_each_as_alone(make, fmus, fmi, tmp_path, golden_readings):
    """Two instances from one extraction (one loaded binary), on different inputs (golden ticks
    0.. and 3000..) and parameters, stepped in turn: each equals its run alone in an extraction
    of its own."""
    import dataclasses

    specs = (controller_spec(), dataclasses.replace(controller_spec(), k_p=0.3, mu=0.2))
    inputs = (golden_readings[:TWO_TICKS], golden_readings[3000 : 3000 + TWO_TICKS])
    folder = _unzipped(fmus, fmi, tmp_path / "shared")
    pair = [FmuController(s, fmus[fmi], fmi=fmi, unzipdir=folder, instance_name=f"i{k}") for k, s in enumerate(specs)]
    try:
        for c, r in zip(pair, inputs):
            c.reset(r[0])
        together = [[], []]
        for j in range(TWO_TICKS):
            for k, c in enumerate(pair):
                c.step(inputs[k][j])
                together[k].append(np.concatenate([c.last["y"], [c.last["status"]], c.last["qp_status"]]))
    finally:
        for c in pair:
            c.close()
    for k, (s, r) in enumerate(zip(specs, inputs)):
        alone = FmuController(s, fmus[fmi], fmi=fmi, unzipdir=_unzipped(fmus, fmi, tmp_path / f"alone{k}"))
        try:
            np.testing.assert_array_equal(np.array(together[k]), _run(alone, r), err_msg=f"instance {k}")
        finally:
            alone.close()
    assert not np.array_equal(together[0], together[1])


@pytest.mark.parametrize("fmi", [2, 3])
def test_one_instance_more_than_the_pool_is_refused_with_a_logged_reason(make, fmus, fmi, tmp_path, readings):
    folder = _unzipped(fmus, fmi, tmp_path / "fmu")
    n = controller_spec().instances
    held = [make(fmi, unzipdir=folder, instance_name=f"i{k}") for k in range(n)]
    with pytest.raises(FmuControllerError, match="instantiate failed") as e:
        make(fmi, unzipdir=folder, instance_name="one_more")
    assert re.search(rf"refused: {n} instances of WalkerXController already run in this process, as many as the "
                     r"controller was generated for .*free one first", str(e.value)), str(e.value)  # fmt: skip
    first = held[0]
    first.reset(readings[0])
    cmd = first.step(readings[0])
    assert cmd.status == 0 and np.all(np.isfinite(cmd.q_cmd))  # the others are unharmed
    first.close()
    again = make(fmi, unzipdir=folder, instance_name="again")  # a freed instance's workspaces are free again
    again.reset(readings[0])
    assert again.step(readings[0]).status == 0


def test_fmi2_instantiate_returns_null_for_one_more_and_logs_why(fmus, tmp_path):
    """At the C API: fmi2Instantiate's NULL and the logger's message, with FMPy's plain calls."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
    from fmpy.fmi2 import defaultCallbacks as default

    from sim.fmu_controller import _FMI2_LOGGER

    folder = _unzipped(fmus, 2, tmp_path / "fmu")
    md = read_model_description(str(fmus[2]))
    n = controller_spec().instances
    slaves = [
        FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"s{k}")
        for k in range(n + 1)
    ]  # fmt: skip
    for s in slaves[:n]:
        s.instantiate()
    logged = []
    one_more = slaves[n]
    one_more.dll.fmi2Instantiate.restype = ctypes.c_void_p  # the fmi2Component, None for NULL

    def logger(env, name, status, category, fmt, text):
        logged.append((text or fmt).decode())

    c_logger = _FMI2_LOGGER(logger)  # fmu_fmi2.c passes the text as the one variadic argument
    cb = fmi2CallbackFunctions()
    cb.logger = ctypes.cast(c_logger, type(cb.logger))
    cb.allocateMemory, cb.freeMemory = default.allocateMemory, default.freeMemory
    handle = one_more.dll.fmi2Instantiate(
        b"one_more", 1, md.guid.encode(), (folder.as_uri() + "/resources").encode(), ctypes.byref(cb), 0, 0
    )
    assert handle is None
    assert any(f"{n} instances of WalkerXController already run" in m for m in logged), logged
    for s in slaves[:n]:
        s.freeInstance()


def test_separately_loaded_copies_are_independent(make, readings):
    """Two extractions are two copies of the binary, each with its own OSQP workspaces: both run,
    and stepping one does not disturb the other (FMI 2 and FMI 3 side by side, too)."""
    a, b, c = make(2), make(2), make(3)
    for x in (a, b, c):
        x.reset(readings[0])
    for r in readings[:10]:
        ya = a.step(r)
        yc = c.step(r)
        np.testing.assert_array_equal(ya.q_cmd, yc.q_cmd)
    b_first = b.step(readings[0])  # b starts now, after a has run 10 ticks
    a_again = FmuController(controller_spec(), fmi=2)
    try:
        a_again.reset(readings[0])
        np.testing.assert_array_equal(b_first.q_cmd, a_again.step(readings[0]).q_cmd)
    finally:
        a_again.close()


@pytest.mark.parametrize("fmi", [2, 3])
def test_calls_out_of_order_are_errors_with_a_reason_and_reset_recovers(make, fmi, readings):
    c = make(fmi)
    with pytest.raises(FMICallException):
        _do_step(c, 0.0, 0.001)  # still instantiated
    assert re.search(r"DoStep: not allowed in instantiated; allowed in: step mode", _last_error(c)), c.messages
    with pytest.raises(FMICallException):
        c._slave.exitInitializationMode()  # now in the error phase
    assert "error (after an error only getters, reset and free are allowed)" in _last_error(c)
    c._slave.reset()
    c.reset(readings[0])
    assert c.step(readings[0]).status == 0
    c._slave.terminate()
    with pytest.raises(FMICallException):
        _do_step(c, 0.001, 0.001)
    assert "not allowed in terminated" in _last_error(c)
    assert len(_get(c, ["q_cmd[1]"])) == 1  # getters still work after terminate and after the error


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name, kind", [("q[3]", "input"), ("wrench[10]", "input"), ("mu", "parameter")])
def test_nan_values_are_refused_and_nothing_is_set(make, fmi, readings, name, kind):
    c = make(fmi)
    c.reset(readings[0])
    before = _get(c, [name])
    with pytest.raises(FMICallException):
        _set(c, ["q[1]", name], [0.1, math.nan])
    assert f"{name} (vr {_vr(c, name)}) = nan refused: {kind}s must be finite (nothing was set)" in _last_error(c)
    assert _get(c, [name]) == before and _get(c, ["q[1]"]) != [0.1]
    c.reset(readings[0])  # fmi*Reset: the error phase admits nothing else
    with pytest.raises(FMICallException):
        _set(c, [name], [math.inf])
    assert "= inf refused" in _last_error(c)


@pytest.mark.parametrize("fmi", [2, 3])
def test_bad_arguments_are_errors_not_crashes(make, fmi, readings):
    c = make(fmi)
    c.reset(readings[0])
    s = c._slave
    with pytest.raises(FMICallException):
        _set(c, ["q_cmd[1]"], [0.0])
    assert "q_cmd[1] (vr" in _last_error(c) and "is an output: only inputs and parameters can be set" in _last_error(c)
    c.reset(readings[0])
    with pytest.raises(FMICallException):
        (s.getReal if fmi == 2 else s.getFloat64)([100000])
    assert "value reference 100000 does not exist" in _last_error(c)
    c.reset(readings[0])
    with pytest.raises(FMICallException):
        (s.getInteger if fmi == 2 else s.getInt32)([_vr(c, "q[1]")])
    assert "is a real variable" in _last_error(c)
    # NULL pointers straight through ctypes
    c.reset(readings[0])
    dll = s.dll
    if fmi == 2:
        f = dll.fmi2GetReal
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
        assert f(s.component, None, 3, None) == ERROR
        assert "must not be NULL" in _last_error(c)
        dll.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        assert dll.fmi2DoStep(None, 0.0, 0.001, 1) == ERROR
    else:
        f = dll.fmi3GetFloat64
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t]
        assert f(s.component, None, 3, None, 3) == ERROR
        assert "must not be NULL" in _last_error(c)
        vr, val = (ctypes.c_uint32 * 2)(1, 2), (ctypes.c_double * 2)()
        c.reset(readings[0])
        assert f(s.component, vr, 2, val, 1) == ERROR
        assert "nValues 1 must equal nValueReferences 2" in _last_error(c)
        d = dll.fmi3DoStep
        d.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + [ctypes.c_void_p] * 4
        assert d(None, 0.0, 0.001, True, None, None, None, None) == ERROR


@pytest.mark.parametrize("fmi", [2, 3])
def test_wrong_token_and_unsupported_interfaces_are_refused(fmus, fmi, tmp_path):
    folder = tmp_path / "fmu"
    zipfile.ZipFile(fmus[fmi]).extractall(folder)
    so = folder / ("binaries/linux64" if fmi == 2 else "binaries/x86_64-linux") / "WalkerXController.so"
    dll = ctypes.CDLL(str(so))
    messages = []
    if fmi == 2:
        from fmpy.fmi2 import defaultCallbacks as dc
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, st, cat, msg: messages.append(msg.decode()))
        cb.allocateMemory, cb.freeMemory = dc.allocateMemory, dc.freeMemory
        addLoggerProxy(ctypes.byref(cb))
        f = dll.fmi2Instantiate
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p]
        f.argtypes += [ctypes.c_int, ctypes.c_int]
        assert f(b"x", 1, b"not-the-hash", b"", ctypes.byref(cb), 0, 0) is None
        assert f(b"x", 0, controller_spec().hash().encode(), b"", ctypes.byref(cb), 0, 0) is None  # ME
        assert "Co-Simulation only" in messages[-1]
    else:
        from fmpy.fmi3 import fmi3LogMessageCallback

        log = fmi3LogMessageCallback(lambda env, st, cat, msg: messages.append(msg.decode()))
        f = dll.fmi3InstantiateCoSimulation
        f.restype = ctypes.c_void_p
        f.argtypes = [ctypes.c_char_p] * 3 + [ctypes.c_bool] * 4 + [ctypes.c_void_p, ctypes.c_size_t]
        f.argtypes += [ctypes.c_void_p, fmi3LogMessageCallback, ctypes.c_void_p]
        assert f(b"x", b"not-the-hash", b"", 0, 0, 0, 0, None, 0, None, log, None) is None
        token = controller_spec().hash().encode()
        assert f(b"x", token, b"", 0, 0, 1, 0, None, 0, None, log, None) is None  # eventModeUsed
        assert "no event mode" in messages[-1]
    assert any('token "not-the-hash" does not match this binary\'s spec hash' in m for m in messages), messages


@pytest.mark.parametrize("fmi", [2, 3])
def test_larger_steps_are_sub_stepped_and_other_steps_refused(make, fmi, readings):
    one, five = make(fmi), make(fmi)
    for c in (one, five):
        c.reset(readings[3])
        c._set_inputs(readings[3])
    for k in range(5):
        _do_step(one, k * 0.001, 0.001)
    _do_step(five, 0.0, 0.005)  # five ticks, inputs held
    names = [v.name for v in one.md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
    assert _get(one, names) == _get(five, names)
    assert _get(five, ["time"]) == [pytest.approx(0.005, abs=1e-12)]
    with pytest.raises(FMICallException):
        _do_step(five, 0.005, 0.0015)
    assert re.search(r"communication step 0.0015 s refused: the controller runs at a fixed 0.001 s", _last_error(five))
    with pytest.raises(FMICallException):
        _do_step(one, 0.007, 0.001)  # the FMU is at 0.005 s
    assert "currentCommunicationPoint 0.007 s is not the FMU's time 0.005 s" in _last_error(one)


@pytest.mark.parametrize("fmi", [2, 3])
def test_outputs_before_the_first_step_hold_the_measured_q(make, fmi, readings):
    from codegen.control.status import STATUS
    from sim.ctl_library import CtlLibrary

    c = make(fmi)
    r = readings[0]
    c.reset(r)
    out = c.outputs()
    lib = CtlLibrary()
    q_min, q_max = (np.array(lib.symbol(ctypes.c_double * 14, n)) for n in ("ctl_q_min", "ctl_q_max"))
    np.testing.assert_array_equal(out["y"][:14], np.clip(r.q, q_min, q_max))
    assert np.all(out["y"][14:28] == 0.0)
    assert out["status"] == STATUS["NOT_INITIALIZED"]
    # setting inputs does not move the outputs (no direct feedthrough); doStep does
    c._set_inputs(readings[5])
    np.testing.assert_array_equal(c.outputs()["y"], out["y"])
    assert c.step(readings[5]).status == 0 and c.outputs()["status"] == 0


@pytest.mark.parametrize("fmi", [2, 3])
def test_logging_reports_transitions_and_status_changes(make, fmi, readings):
    c = make(fmi, logging_on=True)
    c.reset(readings[0])
    c.step(readings[0])
    assert any("step mode" in m for m in c.messages), c.messages
    bad = SensorReading(0.0, readings[1].q + 100.0, readings[1].dq, readings[1].tau, readings[1].wrench)
    cmd = c.step(bad)  # finite but implausible: the controller holds, the FMU warns
    assert cmd.status == 5
    assert any(m.startswith(f"[{WARNING}] logStatusWarning") and "controller status 5" in m for m in c.messages)
    c.step(readings[2])
    assert any("controller status back to ok" in m for m in c.messages)
    quiet = make(fmi)  # logging off: no event messages, warnings still come
    quiet.reset(readings[0])
    quiet.step(readings[0])
    assert quiet.messages == []


@pytest.mark.parametrize("fmi", [2])
def test_after_reset_a_rerun_reproduces_the_first_run(make, fmi, readings):
    c = make(fmi)
    runs = []
    for _ in range(2):
        c.reset(readings[0])
        runs.append(np.array([c.step(r).q_cmd for r in readings * 10]))
    np.testing.assert_array_equal(runs[0], runs[1])
