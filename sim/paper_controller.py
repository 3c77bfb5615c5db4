"""The paper's controller as sim backends: `reference` (Python, qpOASES) and `c` (the generated C
through the shared library). Both take the scenario's controller settings as tunable parameters,
so the one generated C serves every scenario.
"""

from __future__ import annotations

import time

import numpy as np

from codegen.control.reference import ReferenceController
from codegen.control.signals import param_values
from codegen.control.stages import build
from codegen.control.status import message
from codegen.robot.functions import load
from sim import robot
from sim.controller import ControllerCommand, SensorReading


def controller_spec(**changes):
    """The active robot's ControllerSpec (sim/robot.py) with `changes`."""
    return robot.active().controller_spec(**changes)


def spec_for(scenario):
    s = scenario.controller
    changes = {} if s.K_j is None else {"K_j": (s.K_j,) * len(controller_spec().K_j)}
    changes.update(internal_force_mode=s.internal_force, constant_internal_force=s.internal_force_n, mu=s.mu, lam=s.lam)
    changes.update(start_clamped=s.start_clamped)
    changes.update(dict(s.params))
    return controller_spec(**changes)


class _Backend:
    """Shared glue: SensorReading -> flat input, flat output -> ControllerCommand."""

    def __init__(self, spec, functions):
        self.spec, self.f = spec, functions
        self.step_times: list[float] = []
        self.operator = {"mode_request": 0.0, "pregrasp": np.zeros((6, 2)), "move_offset": np.zeros(3)}

    def request(self, code: int, pregrasp=None, move_offset=None) -> None:
        """The operator's request inputs from the next step on (pregrasp (2, 6) left, right;
        move_offset (3,); both kept when None)."""
        self.operator["mode_request"] = float(code)
        if pregrasp is not None:
            self.operator["pregrasp"] = np.reshape(pregrasp, (2, 6)).T.copy()
        if move_offset is not None:
            self.operator["move_offset"] = np.reshape(move_offset, 3).copy()

    def _u(self, r: SensorReading) -> np.ndarray:
        sensors = {"q": r.q, "dq": r.dq, "tau": r.tau, "wrench": np.asarray(r.wrench).T}
        return self.f.u.pack_numeric({**sensors, **self.operator})

    def _command(self, y: np.ndarray, status: int, qp_failures: int) -> ControllerCommand:
        ys = self.f.y.unpack(y)
        return ControllerCommand(
            q_cmd=ys["q_cmd"].copy(),
            dq_cmd=ys["dq_cmd"].copy(),
            internal_force_target=float(ys["internal_force_target"][0]),
            internal_force=float(ys["internal_force"][0]),
            tau_l_hat=ys["tau_l_hat"].copy(),
            status=int(status),
            status_message=message(int(status)),
            qp_failures=int(qp_failures),
            mode=int(ys["mode"][0]),
            mode_status=int(ys["mode_status"][0]),
            mu_estimate=float(ys["mu_estimate"][0]),
            mu_confidence=float(ys["mu_confidence"][0]),
        )


class ReferenceBackend(_Backend):
    name = "reference"

    def __init__(self, spec):
        super().__init__(spec, build(spec, load(spec.robot)))
        self.spec_hash = controller_spec().hash()  # what `make generate` builds from
        self.ctl = ReferenceController(self.f)
        self.x = self.ctl.initial_state()
        self.last_info: dict = {}

    def reset(self, reading: SensorReading) -> None:
        self.x = self.ctl.initial_state()
        self.request(0, np.zeros((2, 6)), np.zeros(3))

    def step(self, reading: SensorReading) -> ControllerCommand:
        t0 = time.perf_counter()
        y, self.x, info = self.ctl.step(self._u(reading), self.x)
        self.step_times.append(time.perf_counter() - t0)
        self.last_info = info
        failures = sum(1 for s in info["qp_status"].values() if s not in (0, 4))
        return self._command(y, info["status"], failures)


class CBackend(_Backend):
    name = "c"

    def __init__(self, spec):
        from sim.ctl_library import CtlLibrary

        self.lib = CtlLibrary()  # first: a missing library says `make lib` before the robot layer is exported
        super().__init__(spec, build(spec, load(spec.robot)))
        self.spec_hash = self.lib.manifest["spec_hash"]
        if self.lib.manifest["dimensions"]["np"] != self.f.p.size:
            raise RuntimeError(f"{self.lib.generated} does not fit the spec's parameter layout: run make generate lib")
        self.ctl = self.lib.controller(self.f.p.pack_numeric(param_values(spec)))

    @property
    def last(self) -> dict:
        """The last step's output (CController.result)."""
        return self.ctl.result()

    def reset(self, reading: SensorReading) -> None:
        self.ctl.reset()
        self.ctl.request(0, np.zeros((2, 6)), np.zeros(3))

    def request(self, code: int, pregrasp=None, move_offset=None) -> None:
        self.ctl.request(code, pregrasp, move_offset)

    def step(self, reading: SensorReading) -> ControllerCommand:
        c = self.ctl
        t0 = time.perf_counter()
        status = c.compute(reading.q, reading.dq, reading.tau, reading.wrench, reading.t)
        self.step_times.append(time.perf_counter() - t0)
        out = c.out
        # The C output carries y's blocks as its own fields (fill_output), no unpacking needed.
        return ControllerCommand(
            q_cmd=c.q_cmd.copy(),
            dq_cmd=c.dq_cmd.copy(),
            internal_force_target=out.internal_force_target,
            internal_force=out.internal_force,
            tau_l_hat=c.tau_l_hat.copy(),
            status=status,
            status_message=message(status),
            qp_failures=sum(1 for s in out.qp_status if s not in (0, 4)),
            mode=out.mode,
            mode_status=out.mode_status,
            mu_estimate=out.mu_estimate,
            mu_confidence=out.mu_confidence,
        )

    def close(self) -> None:
        self.ctl.close()


def make_reference(scenario) -> ReferenceBackend:
    return ReferenceBackend(spec_for(scenario))


def make_c(scenario) -> CBackend:
    return CBackend(spec_for(scenario))
