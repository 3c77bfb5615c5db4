"""The controller's QPs, in the order of their ids: CTL_QP_<NAME>_ID, ctl_qp_table (<spec>_qp_pool.h),
CtlOutput's qp_* arrays and the FMU's qp_status[k]. Each entry: name (the generated symbols', the
stage's in stages.ControllerFunctions.qp_functions, OSQP's settings in emit/osqp_code.py), the
short name the interface docs list and the label the FMU's descriptions use."""

QPS = {
    "friction": ("friction", "friction QP (9)"),
    "level1": ("level 1", "level-1 QP (15)"),
    "level2": ("level 2", "level-2 QP (16)"),
}
QP_NAMES = tuple(QPS)
QP_LABELS = tuple(label for _, label in QPS.values())
QP_ORDER = ", ".join(short for short, _ in QPS.values())  # "friction, level 1, level 2"
