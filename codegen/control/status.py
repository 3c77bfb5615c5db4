"""Controller and QP status codes: one table, shared by the Python reference and the generated
C header (enum + message table, sentinel last)."""

from __future__ import annotations

# (name, message); the value is the index, a contract (logs, FMU outputs, the runtime's
# packets): new codes are appended. Among the QP outcomes a tick reports the worst (later in the
# list); the holds below them end the tick at once. OBJECT_LOST (latched) is reported on a tick
# whose QPs went well or only the friction QP or level 2 failed; a level-1 failure outranks it.
CONTROLLER_STATUS = [
    ("OK", "ok"),
    ("FRICTION_QP_FAILED", "friction QP (9) did not converge: kept the last internal force target"),
    (
        "FRICTION_QP_INFEASIBLE",
        "friction QP (9) infeasible: more load than the safe cones hold below normal_force_max; squeezing with it",
    ),
    ("LEVEL2_FAILED", "level-2 QP (16) failed: commanded the level-1 solution"),
    ("LEVEL1_FAILED", "level-1 QP (15) failed: holding the last command"),
    ("INPUT_OUT_OF_RANGE", "a sensor value is outside its plausible range: holding the last command"),
    ("INPUT_NOT_FINITE", "a sensor value is NaN or infinite: holding the last command"),
    ("NOT_INITIALIZED", "the state was not initialised by ctl_init (or was released): holding"),
    ("PARAM_OUT_OF_RANGE", "a parameter is NaN or outside its allowed range: holding the last command"),
    ("OUTPUT_NOT_FINITE", "the computed command is not finite: holding the last command"),
    (
        "OBJECT_LOST",
        "object lost: the squeeze collapsed or the plates closed past the grasp; squeeze zero, arms holding",
    ),
]
STATUS = {name: k for k, (name, _) in enumerate(CONTROLLER_STATUS)}

QP_STATUS = [
    ("SOLVED", "solved"),
    ("MAX_ITER", "iteration limit reached"),
    ("INFEASIBLE", "primal infeasible"),
    ("FAILED", "solver failed"),
    ("SKIPPED", "not solved this tick"),
]
QP = {name: k for k, (name, _) in enumerate(QP_STATUS)}


def message(code: int) -> str:
    if 0 <= code < len(CONTROLLER_STATUS):
        return CONTROLLER_STATUS[code][1]
    return f"unknown status {code}"
