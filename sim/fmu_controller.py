"""The `fmu` backend: the controller FMU (build/fmu/, `make fmu`) through FMPy's FMU slave API.

Every tick: set the 54 inputs, fmi2DoStep / fmi3DoStep over one 1 ms communication step (one
ctl_step inside the FMU), read the outputs. The scenario's controller settings become the FMU's
tunable parameters at initialisation, so the one FMU serves every scenario. The FMU's binary is
the same C as the `c` backend's libctl.so (runtime_c/ + generated/), built into its own shared
library, so both can run side by side in one process. The FMU allows the spec's `instances`
instances per loaded binary (canBeInstantiatedOnlyOncePerProcess="false"; its pool of OSQP
workspaces), refusing one more: close() frees one.
"""

from __future__ import annotations

import ctypes
import functools
import shutil
import time
from pathlib import Path

import numpy as np

from codegen.control.signals import input_layout, param_layout, param_values
from codegen.control.status import message
from sim.controller import ControllerCommand, SensorReading

ROOT = Path(__file__).resolve().parents[1]
FMU_DIR = ROOT / "build" / "fmu"


def default_fmu(fmi: int) -> Path:
    """The active robot's FMU of FMI version `fmi` (`make fmu ROBOT=<robot>`)."""
    from sim import robot

    name = robot.active().fmu_name
    return FMU_DIR / (f"{name}.fmu" if fmi == 2 else f"{name}_fmi3.fmu")


DT = 0.001  # [s] the FMU's fixed communication step
# fmi2CallbackLogger with the one variadic argument fmu_fmi2.c passes (the message text).
_FMI2_LOGGER = ctypes.CFUNCTYPE(
    None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p
)


class FmuControllerError(RuntimeError):
    """The FMU is missing, does not fit the spec, or refused a call (the FMU's log says why)."""


class FmuController:
    """One FMU instance driven tick by tick. spec: the ControllerSpec whose tunable parameters
    are set (its generated layout must be the FMU's); fmi: 2 or 3; logging_on: the FMU's debug
    logging (state changes); its warnings and errors are always collected in `messages`.
    unzipdir: an already extracted copy of the FMU to load the binary from (kept on close); by
    default the FMU is extracted into a fresh temporary folder (removed on close). Instances
    loaded from one folder share one copy of the binary, hence its pool of OSQP workspaces (each
    holds one set of it)."""

    name = "fmu"

    def __init__(
        self,
        spec,
        fmu: Path | None = None,
        fmi: int = 2,
        instance_name: str = "controller",
        logging_on: bool = False,
        unzipdir: Path | None = None,
    ):
        from fmpy import extract, read_model_description

        self.fmi = fmi
        path = Path(fmu or default_fmu(fmi))
        if not path.exists():
            from sim import robot

            raise FmuControllerError(f"{path} not found: build the FMUs with `{robot.make_command('fmu')}`")
        self.md = read_model_description(str(path))
        if self.md.fmiVersion[0] != str(fmi):
            raise FmuControllerError(f"{path} is an FMI {self.md.fmiVersion} FMU, not FMI {fmi}")
        self.messages: list[str] = []
        self.step_times: list[float] = []
        self.spec = spec
        self.spec_hash = self.md.guid if fmi == 2 else self.md.instantiationToken  # the spec hash it was built from
        byname = {v.name: v for v in self.md.modelVariables}
        p = param_layout(spec)
        self.param_vrs, self.params = [], p.pack_numeric(param_values(spec))
        for b in p.blocks:
            names = [b.name] if b.size == 1 else [f"{b.name}[{k + 1}]" for k in range(b.size)]
            missing = [n for n in names if n not in byname or byname[n].causality != "parameter"]
            if missing:
                raise FmuControllerError(f"{path.name} has no parameter {missing[0]}: rebuild it with `make fmu`")
            self.param_vrs += [byname[n].valueReference for n in names]
        by_kind = {c: [v for v in self.md.modelVariables if v.causality == c] for c in ("input", "output")}
        self.input_vrs = [v.valueReference for v in by_kind["input"]]
        u = input_layout(len(spec.robot.joints))
        if len(self.input_vrs) != u.size:
            blocks = ", ".join(b.name for b in u.blocks)
            raise FmuControllerError(f"{path.name} has {len(self.input_vrs)} inputs, expected {u.size} ({blocks})")
        # the operator's inputs after the sensors' 54: mode_request, pregrasp (left, right), move_offset
        self.operator = np.zeros(u.size - u.offset("mode_request"))
        real_out = [v for v in by_kind["output"] if v.type in ("Real", "Float64")]
        self.output_vrs = [v.valueReference for v in real_out]
        self.output_index = {v.name: k for k, v in enumerate(real_out)}
        status = {v.name: v.valueReference for v in by_kind["output"] if v.type not in ("Real", "Float64")}
        n_qp = sum(1 for name in status if name.startswith("qp_status["))  # the description's QPs
        self.status_vrs = [status["status"]] + [status[f"qp_status[{k}]"] for k in range(1, n_qp + 1)]
        self._own_unzipdir = unzipdir is None
        self._unzipdir = extract(str(path)) if unzipdir is None else str(unzipdir)
        self._logging_on = logging_on
        try:
            self._slave = self._instantiate(instance_name)
        except Exception:
            self._slave = None
            if self._own_unzipdir:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise
        self._started = False
        self._t = 0.0
        self._ticks = 0
        self.last: dict = {}

    # -- FMPy plumbing ---------------------------------------------------------------------------
    def _log(self, text: str) -> None:
        self.messages.append(text)

    def _instantiate(self, instance_name: str):
        md = self.md
        ident = md.coSimulation.modelIdentifier
        if self.fmi == 2:
            from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
            from fmpy.fmi2 import defaultCallbacks as default

            slave = FMU2Slave(
                guid=md.guid, unzipDirectory=self._unzipdir, modelIdentifier=ident, instanceName=instance_name
            )

            def logger(env, name, status, category, fmt, text):
                # fmu_fmi2.c logs as logger(env, name, status, category, "%s", text); FMPy's own
                # formatting proxy keeps one Python logger per process, so each instance takes
                # the text argument itself.
                body = text if fmt == b"%s" and text else fmt
                self._log(f"[{status}] {category.decode()}: {body.decode(errors='replace')}")

            c_logger = _FMI2_LOGGER(logger)
            cb = fmi2CallbackFunctions()
            cb.logger = ctypes.cast(c_logger, type(cb.logger))
            cb.allocateMemory, cb.freeMemory = default.allocateMemory, default.freeMemory
            self._callbacks = (cb, c_logger)  # kept alive as long as the instance
            call = functools.partial(slave.instantiate, callbacks=cb, loggingOn=self._logging_on)
        else:
            from fmpy.fmi3 import FMU3Slave

            slave = FMU3Slave(
                guid=md.guid, unzipDirectory=self._unzipdir, modelIdentifier=ident, instanceName=instance_name
            )

            def log_message(env, status, category, msg):
                self._log(f"[{status}] {category.decode()}: {msg.decode()}")

            self._callbacks = (log_message,)
            call = functools.partial(slave.instantiate, loggingOn=self._logging_on, logMessage=log_message)
        try:
            self._try(call, "instantiate")
        except FmuControllerError:
            slave.freeLibrary()
            raise
        return slave

    def _try(self, call, what: str):
        try:
            return call()
        except Exception as exc:
            raise FmuControllerError(f"FMU {what} failed: {exc}; FMU log: {' | '.join(self.messages[-3:])}") from exc

    def request(self, code: int, pregrasp=None, move_offset=None) -> None:
        """The operator's request inputs from the next step on (pregrasp (2, 6) left, right;
        move_offset (3,); both kept when None; code 0 takes a request back)."""
        self.operator[0] = float(code)
        if pregrasp is not None:
            self.operator[1:13] = np.reshape(pregrasp, 12)
        if move_offset is not None:
            self.operator[13:16] = np.reshape(move_offset, 3)

    def _set_inputs(self, r: SensorReading) -> None:
        u = np.concatenate([r.q, r.dq, r.tau, np.asarray(r.wrench, float).reshape(12), self.operator])
        if self.fmi == 2:
            self._slave.setReal(self.input_vrs, list(u))
        else:
            self._slave.setFloat64(self.input_vrs, list(u))

    def _outputs(self) -> tuple[np.ndarray, list[int]]:
        s = self._slave
        if self.fmi == 2:
            return np.array(s.getReal(self.output_vrs)), s.getInteger(self.status_vrs)
        return np.array(s.getFloat64(self.output_vrs)), s.getInt32(self.status_vrs)

    # -- the Controller interface ----------------------------------------------------------------
    def reset(self, reading: SensorReading) -> None:
        """Back to the first tick: fmi*Reset if the FMU has run, parameters, initialisation."""
        s = self._slave
        if self._started:
            self._try(s.reset, "reset")
        self._t, self._ticks = 0.0, 0
        self.operator[:] = 0.0

        def init():
            if self.fmi == 2:
                s.setupExperiment(startTime=0.0)
                s.setReal(self.param_vrs, list(self.params))
                s.enterInitializationMode()
            else:
                s.setFloat64(self.param_vrs, list(self.params))
                s.enterInitializationMode(startTime=0.0)
            self._set_inputs(reading)
            s.exitInitializationMode()

        self._try(init, "initialisation")
        self._started = True

    def outputs(self) -> dict:
        """The FMU's outputs now: {'y': (97,) in the controller's output layout, 'status', 'qp_status'}."""
        y, st = self._outputs()
        return {"y": y, "status": int(st[0]), "qp_status": [int(v) for v in st[1:]]}

    def output(self, name: str) -> float:
        return float(self.outputs()["y"][self.output_index[name]])

    def step(self, reading: SensorReading) -> ControllerCommand:
        if not self._started:
            self.reset(reading)
        t0 = time.perf_counter()
        self._set_inputs(reading)
        self._try(lambda: self._slave.doStep(self._t, DT), f"doStep at t = {self._t:.3f} s")
        self._ticks += 1
        self._t = self._ticks * DT
        out = self.outputs()
        self.step_times.append(time.perf_counter() - t0)
        self.last = out
        y, idx = out["y"], self.output_index

        def block(name: str, n: int = 14) -> np.ndarray:
            return y[[idx[f"{name}[{k + 1}]"] for k in range(n)]]

        return ControllerCommand(
            q_cmd=block("q_cmd"),
            dq_cmd=block("dq_cmd"),
            internal_force_target=float(y[idx["internal_force_target"]]),
            internal_force=float(y[idx["internal_force"]]),
            tau_l_hat=block("tau_l_hat"),
            status=out["status"],
            status_message=message(out["status"]),
            qp_failures=sum(1 for q in out["qp_status"] if q not in (0, 4)),
            mode=int(y[idx["mode"]]),
            mode_status=int(y[idx["mode_status"]]),
            mu_estimate=float(y[idx["mu_estimate"]]),
            mu_confidence=float(y[idx["mu_confidence"]]),
        )

    def close(self) -> None:
        """Terminates and frees the instance (the process may then instantiate the FMU again)."""
        s = getattr(self, "_slave", None)
        if s is None:
            return
        self._slave = None
        try:
            if self._started:
                s.terminate()
        except Exception:
            pass
        s.freeInstance()
        if self._own_unzipdir:
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def make_fmu(scenario) -> FmuController:
    from sim.paper_controller import spec_for

    return FmuController(spec_for(scenario))
