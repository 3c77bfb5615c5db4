"""The generated C controller (runtime_c/ + generated/) loaded as a shared library via ctypes.

    lib = CtlLibrary()                     # build/runtime/libctl.so, generated/walkerx/manifest.json
    ctl = lib.controller()                 # ctl_init with the spec's default parameters
    out = ctl.step(q, dq, tau, wrench)     # one ctl_step; a dict of numpy arrays and statuses
    other = lib.controller(params)         # a second, independent instance (its own state and
                                           # OSQP workspaces)

Each controller() is an instance of its own: up to the spec's `instances` (manifest) at once per
loaded library, each holding one set of the library's pool of OSQP workspaces until close();
one more raises CtlError. The library's symbols carry the spec's name (walkerx_ctl_step): use
function() / symbol() to reach them by their short names.
"""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_LIBRARY = ROOT / "build" / "runtime" / "libctl.so"
DEFAULT_GENERATED = ROOT / "generated" / "walkerx"


class CtlError(RuntimeError):
    pass


def _check_spec_hash(lib: ctypes.CDLL, prefix: str, library: Path, generated: Path, expected: str) -> None:
    """Refuses a library built from another spec than the manifest describes: its structs and
    parameters would be read with the wrong layout, or mean something else."""
    try:
        get = getattr(lib, f"{prefix}ctl_spec_hash")
    except AttributeError:
        raise CtlError(
            f"{library} has no {prefix}ctl_spec_hash: it was built from another spec than {generated}/manifest.json "
            f"describes (its symbols carry its spec's name), or before the symbols were prefixed: rerun `make lib`"
        ) from None
    get.restype = ctypes.c_char_p
    built = get().decode()
    if built != expected:
        raise CtlError(
            f"{library} was built from spec {built[:16]}, but {generated}/manifest.json describes spec "
            f"{expected[:16]}: build the library from that folder (`make lib GEN={generated}`) or load the matching one"
        )


class CtlLibrary:
    """library, generated: the shared library and the generated folder it was built from (None:
    the active robot's, sim/robot.py: build/<robot>/libctl.so, generated/<robot>/)."""

    def __init__(self, library: Path | None = None, generated: Path | None = None):
        if library is None or generated is None:
            from sim import robot

            r = robot.active()
            library = r.library if library is None else library
            generated = r.generated if generated is None else generated
        if not Path(library).exists():
            gen = Path(generated)
            robot_gen = gen.parent == DEFAULT_GENERATED.parent and (gen.parent.parent / "models" / gen.name).is_dir()
            make = (
                "make lib"
                if gen == DEFAULT_GENERATED
                else f"make lib ROBOT={gen.name}"
                if robot_gen
                else f"make lib GEN={gen}"
            )
            raise CtlError(f"{library} not found: run `{make}` first")
        self.library, self.generated = Path(library), Path(generated)
        self.manifest = json.loads((Path(generated) / "manifest.json").read_text())
        lib = ctypes.CDLL(str(library))
        self.prefix = self.manifest["symbol_prefix"]
        self.instances = self.manifest["instances"]
        _check_spec_hash(lib, self.prefix, library, Path(generated), self.manifest["spec_hash"])
        dims = self.manifest["dimensions"]
        n, self.n, self.np_, self.ny = dims["n"], dims["n"], dims["np"], dims["ny"]
        self.layouts = self.manifest["layouts"]
        D = ctypes.c_double

        class Input(ctypes.Structure):
            _fields_ = [
                ("t", D), ("q", D * n), ("dq", D * n), ("tau", D * n), ("wrench", (D * 6) * 2),
                ("mode_request", ctypes.c_int), ("pregrasp", (D * 6) * 2), ("move_offset", D * 3),
            ]  # fmt: skip

        class Params(ctypes.Structure):
            _fields_ = [("values", D * dims["np"])]

        class Output(ctypes.Structure):
            _fields_ = [
                ("q_cmd", D * n), ("dq_cmd", D * n), ("internal_force_target", D), ("internal_force", D),
                ("tau_l_hat", D * n), ("tau_ext_hat", D * n), ("priority_violation", D),
                ("mu_estimate", D), ("mu_confidence", D), ("status", ctypes.c_int),
                ("bad_input_index", ctypes.c_int), ("bad_param_index", ctypes.c_int), ("qp_status", ctypes.c_int * 3),
                ("qp_iter", ctypes.c_int * 3),
                ("qp_exact_steps", ctypes.c_int * 3), ("mode", ctypes.c_int), ("mode_status", ctypes.c_int),
                ("mode_answer", ctypes.c_int), ("y", D * dims["ny"]),
            ]  # fmt: skip

        self.Input, self.Params, self.Output = Input, Params, Output
        self.lib = lib
        f = self.function
        f("ctl_state_size").restype = ctypes.c_ulong
        f("ctl_init").restype = ctypes.c_int
        f("ctl_step").restype = ctypes.c_int
        for name in ("ctl_init_message", "ctl_status_message", "ctl_qp_status_message"):
            f(name).restype = ctypes.c_char_p
            f(name).argtypes = [ctypes.c_int]
        self.state_size = f("ctl_state_size")()

    def function(self, name: str):
        """The library's function of short name `name` (ctl_step: <spec>_ctl_step)."""
        return getattr(self.lib, self.prefix + name)

    def symbol(self, ctype, name: str):
        """The library's variable of short name `name` as a ctype (ctl_q_min: <spec>_ctl_q_min)."""
        return ctype.in_dll(self.lib, self.prefix + name)

    def default_params(self) -> np.ndarray:
        p = self.Params()
        self.function("ctl_default_params")(ctypes.byref(p))
        return np.array(p.values)

    def status_message(self, code: int) -> str:
        return self.function("ctl_status_message")(code).decode()

    def controller(self, params: np.ndarray | None = None) -> CController:
        return CController(self, self.default_params() if params is None else params)


class CController:
    """One CtlState, an instance of its own: init on creation, release with close() (or when
    garbage-collected)."""

    def __init__(self, lib: CtlLibrary, params: np.ndarray):
        self.lib = lib
        self.open = False
        self._init, self._step = lib.function("ctl_init"), lib.function("ctl_step")
        self._reset, self._release = lib.function("ctl_reset"), lib.function("ctl_release")
        self.state = ctypes.create_string_buffer(lib.state_size)
        self.params = lib.Params()
        self.params.values[:] = np.asarray(params, float)
        self.inp, self.out = lib.Input(), lib.Output()
        # numpy views on the structs' arrays: one copy per array instead of one per element
        inp, out = self.inp, self.out
        self._inputs = [np.ctypeslib.as_array(a) for a in (inp.q, inp.dq, inp.tau, inp.wrench)]
        self.y, self.q_cmd, self.dq_cmd, self.tau_l_hat = (
            np.ctypeslib.as_array(a) for a in (out.y, out.q_cmd, out.dq_cmd, out.tau_l_hat)
        )
        self._step_args = (self.state, ctypes.byref(self.params), ctypes.byref(self.inp), ctypes.byref(self.out))
        rc = self._init(self.state, ctypes.byref(self.params))
        if rc != 0:
            why = lib.function("ctl_init_message")(rc).decode()
            raise CtlError(f"ctl_init refused a controller ({rc}): {why} ({lib.instances} instances)")
        self.open = True

    def state_vector(self) -> np.ndarray:
        """The controller state x (CtlState.x, its first member; offsets CTL_X_*), a copy."""
        nx = self.lib.manifest["dimensions"]["nx"]
        return np.frombuffer(self.state, dtype=np.float64, count=nx).copy()

    def set_params(self, params: np.ndarray) -> None:
        self.params.values[:] = np.asarray(params, float)

    def reset(self) -> None:
        self._reset(self.state)

    def close(self) -> None:
        if self.open:
            self._release(self.state)
            self.open = False

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def request(self, code: int, pregrasp=None, move_offset=None) -> None:
        """The operator's request for the next steps (CtlInput.mode_request, grasp_modes.REQUESTS):
        it acts on the step it changes to nonzero, so set it back to 0 before repeating one.
        pregrasp (2, 6): GRASP's contact poses [p; rotation vector] left, right; move_offset (3):
        LIFT's / PLACE's displacement; both kept when None."""
        self.inp.mode_request = int(code)
        if pregrasp is not None:
            np.ctypeslib.as_array(self.inp.pregrasp)[:] = np.reshape(pregrasp, (2, 6))
        if move_offset is not None:
            np.ctypeslib.as_array(self.inp.move_offset)[:] = np.reshape(move_offset, 3)

    def compute(self, q, dq, tau, wrench, t: float = 0.0) -> int:
        """One ctl_step; returns its status. The output stays in `self.out` (numpy views on it:
        self.y, self.q_cmd, self.dq_cmd, self.tau_l_hat) until the next step."""
        self.inp.t = t
        v_q, v_dq, v_tau, v_wrench = self._inputs
        v_q[:], v_dq[:], v_tau[:], v_wrench[:] = q, dq, tau, np.reshape(wrench, (2, 6))
        return self._step(*self._step_args)

    def step(self, q, dq, tau, wrench, t: float = 0.0) -> dict:
        """One ctl_step; its output as a dict of copies."""
        self.compute(q, dq, tau, wrench, t)
        return self.result()

    def result(self) -> dict:
        """The last step's output, a dict of copies."""
        out = self.out
        return {
            "y": np.array(out.y),
            "q_cmd": np.array(out.q_cmd),
            "dq_cmd": np.array(out.dq_cmd),
            "internal_force_target": out.internal_force_target,
            "internal_force": out.internal_force,
            "tau_l_hat": np.array(out.tau_l_hat),
            "tau_ext_hat": np.array(out.tau_ext_hat),
            "priority_violation": out.priority_violation,
            "mu_estimate": out.mu_estimate,
            "mu_confidence": out.mu_confidence,
            "status": out.status,
            "bad_input_index": out.bad_input_index,
            "bad_param_index": out.bad_param_index,
            "qp_status": list(out.qp_status),
            "qp_iter": list(out.qp_iter),
            "qp_exact_steps": list(out.qp_exact_steps),
            "mode": out.mode,
            "mode_status": out.mode_status,
            "mode_answer": out.mode_answer,
        }
