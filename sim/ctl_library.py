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


_CTYPES = {"double": ctypes.c_double, "int": ctypes.c_int, "long long": ctypes.c_longlong}


def _ctypes_struct(name: str, members: list[dict], conditions: dict[str, bool]) -> type[ctypes.Structure]:
    """The ctypes mirror of a generated struct from its manifest entry (members in order: name,
    C type, dims, only_if); a member whose only_if the library was not compiled with is left out."""
    fields = []
    for m in members:
        cond = m.get("only_if")
        if cond is not None:
            if cond not in conditions:
                raise CtlError(f"{name}.{m['name']}: the manifest's condition {cond} is unknown to this loader")
            if not conditions[cond]:
                continue
        t = _CTYPES[m["type"]]
        for d in reversed(m["dims"]):
            t = t * d
        fields.append((m["name"], t))
    return type(name, (ctypes.Structure,), {"_fields_": fields})


def _check_struct_sizes(lib: ctypes.CDLL, prefix: str, library: Path, mirrors: dict) -> None:
    """Refuses a library whose structs are not the size of their mirrors from the manifest (built
    from another layout, or with other flags): its inputs and outputs would be read at wrong offsets."""
    size = getattr(lib, f"{prefix}ctl_struct_size", None)
    if size is None:
        raise CtlError(
            f"{library} has no {prefix}ctl_struct_size: built before the structs were generated, rerun `make lib`"
        )
    size.restype, size.argtypes = ctypes.c_ulong, [ctypes.c_char_p]
    for name, mirror in mirrors.items():
        c_size = size(name.encode())
        if c_size != ctypes.sizeof(mirror):
            raise CtlError(
                f"{library}: sizeof({name}) is {c_size} bytes, the manifest's layout {ctypes.sizeof(mirror)}: the "
                f"library was built from another layout or with other flags; rebuild it (`make lib`) from the "
                f"manifest's folder"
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
            from sim import robot

            gen = Path(generated)  # a robot's generated/<robot>, or a folder of the user's
            make = (
                robot.make_command("lib", gen.name) if gen.parent == DEFAULT_GENERATED.parent else f"make lib GEN={gen}"
            )
            raise CtlError(f"{library} not found: run `{make}` first")
        self.library, self.generated = Path(library), Path(generated)
        self.manifest = json.loads((Path(generated) / "manifest.json").read_text())
        lib = ctypes.CDLL(str(library))
        self.prefix = self.manifest["symbol_prefix"]
        self.instances = self.manifest["instances"]
        _check_spec_hash(lib, self.prefix, library, Path(generated), self.manifest["spec_hash"])
        dims = self.manifest["dimensions"]
        self.n, self.np_, self.ny = dims["n"], dims["np"], dims["ny"]
        self.layouts = self.manifest["layouts"]
        D = ctypes.c_double
        lib_profiled = getattr(lib, f"{self.prefix}ctl_profiled", None)
        # the conditions a struct member may exist under (the manifest's only_if), as compiled
        self.conditions = {"CTL_PROFILE": bool(lib_profiled()) if lib_profiled else False}
        structs = self.manifest.get("structs")
        if structs is None:
            raise CtlError(
                f"{generated}/manifest.json lists no structs (generated before CtlInput was): `make generate`"
            )
        Input = _ctypes_struct("Input", structs["CtlInput"], self.conditions)
        Output = _ctypes_struct("Output", structs["CtlOutput"], self.conditions)

        class Params(ctypes.Structure):
            _fields_ = [("values", D * dims["np"])]

        _check_struct_sizes(lib, self.prefix, library, {"CtlInput": Input, "CtlOutput": Output, "CtlParams": Params})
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
        """The last step's output, a dict of copies: every member of CtlOutput (the manifest's), real
        arrays as numpy arrays, integer arrays as lists."""
        out, d = self.out, {}
        for name, ctype in self.lib.Output._fields_:
            v = getattr(out, name)
            if isinstance(v, ctypes.Array):
                d[name] = np.array(v) if ctype._type_ is ctypes.c_double else list(v)
            else:
                d[name] = v
        return d
