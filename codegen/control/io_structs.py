"""CtlInput and CtlOutput, the controller's C interface, derived from the signal layouts
(signals.py): one definition, from which codegen/emit/io_code.py writes generated/<robot>/<robot>_io.h
(the structs, and the macros that copy between them and the u and y vectors) and the manifest's
"structs" entry, from which sim/ctl_library.py builds its ctypes mirror (checked against the
library's sizeof at load).

CtlInput is the controller's clock t and every block of the input layout u, in its order: a block
added to input_layout() is a member of CtlInput, packed into u by CTL_INPUT_TO_U, in the manifest and
in the ctypes mirror without another edit. CtlOutput is the y blocks the runtime reads by name
(OUTPUT_COPIES), the tick's statuses, and y itself; bench builds (-DCTL_PROFILE) add the block
timers, so the layout depends on how the library was compiled (`only_if`; the library says with
ctl_profiled()).
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.control.layout import Block, Layout
from codegen.control.qps import QP_ORDER  # the QPs, the order of the qp_* members

# Blocks whose values are integer codes: int members (the vector holds them as doubles).
INTEGER_SIGNALS = ("mode_request", "mode", "mode_status", "mode_answer")
# y blocks copied into named members of CtlOutput, in the struct's order ("*": the tick's own members).
OUTPUT_COPIES = (
    "q_cmd", "dq_cmd", "internal_force_target", "internal_force", "tau_l_hat", "tau_ext_hat", "priority_violation",
    "mu_estimate", "mu_confidence", "*", "mode", "mode_status", "mode_answer",
)  # fmt: skip
# What the C interface adds to a block's layout doc (the layouts' docs serve the FMU and the manifest too).
NOTES = {
    "mode_request": "CTL_REQUEST_*; acts on the tick it changes to nonzero",
    "q_cmd": "always within the joint limits",
    "mode": "CTL_MODE_*",
    "mode_status": "CTL_MODE_STATUS_*",
}
PROFILE_BLOCKS = ("check", "sense", "friction solve", "task", "level-1 solve", "nullspace", "level-2 solve", "command")


@dataclass(frozen=True)
class Member:
    """name; ctype: "double", "int" or "long long"; dims: ((C macro or None, value), ...), () for
    one value; doc; only_if: the macro it exists under (None: always)."""

    name: str
    ctype: str
    dims: tuple = ()
    doc: str = ""
    only_if: str | None = None

    def manifest(self) -> dict:
        out = {"name": self.name, "type": self.ctype, "dims": [v for _, v in self.dims]}
        if self.only_if:
            out["only_if"] = self.only_if
        return out


def _dims(b: Block, n: int) -> tuple:
    """A layout block's C dims: its shape reversed (a (6, 2) block, column by column in the vector,
    is [2][6] in C, the same order in memory), ones dropped; a joint vector's length named CTL_N."""
    dims = [d for d in reversed(b.shape) if d != 1]
    joints = b.shape == (n, 1)
    return tuple(("CTL_N" if joints else None, d) for d in dims)


def _from_block(b: Block, n: int) -> Member:
    ctype = "int" if b.name in INTEGER_SIGNALS else "double"
    note = f"; {NOTES[b.name]}" if b.name in NOTES else ""
    return Member(b.name, ctype, _dims(b, n), f"{b.doc} [{b.unit}]{note}")


def input_struct(u: Layout, n: int) -> tuple[Member, ...]:
    return (Member("t", "double", (), "the controller's clock [s]"),) + tuple(_from_block(b, n) for b in u.blocks)


def output_struct(y: Layout, n: int, n_qp: int) -> tuple[Member, ...]:
    qp = ("CTL_NQP", n_qp)
    tick = (
        Member("status", "int", (), "CtlStatus: the worst of this tick"),
        Member("bad_input_index", "int", (), "offset in the input vector of the first bad value, or -1"),
        Member("bad_param_index", "int", (), "offset (CTL_P_*) of the first bad parameter, or -1"),
        Member("qp_status", "int", (qp,), f"CtlQpStatus of each QP ({QP_ORDER})"),
        Member("qp_iter", "int", (qp,), "OSQP iterations (0 if not solved by OSQP)"),
        Member(
            "qp_exact_steps",
            "int",
            (qp,),
            "steps of the exact solve that decided it, solved or proven infeasible (0: a closed-form shortcut or "
            "active-set steps), or -1 when OSQP solved it, it failed at once or was skipped",
        ),
    )
    blocks = {b.name: b for b in y.blocks}
    out: list[Member] = []
    for name in OUTPUT_COPIES:
        out += tick if name == "*" else [_from_block(blocks[name], n)]
    out.append(Member("y", "double", (("CTL_NY", y.size),), "every output (offsets CTL_Y_*)"))
    out.append(
        Member(
            "profile_ns",
            "long long",
            (("CTL_NPROFILE", len(PROFILE_BLOCKS)),),
            f"bench builds only: nanoseconds of {', '.join(PROFILE_BLOCKS)}",
            only_if="CTL_PROFILE",
        )
    )
    return tuple(out)


def structs(u: Layout, y: Layout, n: int, n_qp: int) -> dict[str, tuple[Member, ...]]:
    return {"CtlInput": input_struct(u, n), "CtlOutput": output_struct(y, n, n_qp)}


def manifest(u: Layout, y: Layout, n: int, n_qp: int) -> dict:
    """The manifest's "structs": struct name -> its members in order (name, type, dims, only_if)."""
    return {name: [m.manifest() for m in members] for name, members in structs(u, y, n, n_qp).items()}
