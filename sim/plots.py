"""PNG plots of one run in the style of the paper's figures (matplotlib, Agg backend).

- fig3 (load scenarios): the internal wrench W_r,x the controller measures and its target
  W*_r,dx through the load phases (paper Fig. 3), with the true pad normal force dotted;
  below it, the box's slip relative to the plates.
- fig5 (push scenarios): the object position (x, y, z, relative to the start) and the
  estimated external joint torques tau_l_hat of the left and of the right arm (paper Fig. 5,
  one column per disturbance case), the true ones dashed; disturbance windows shaded.
- fig7 (joint-limit): the left arm's joint positions with the upper limit of joint 6 as a
  red dashed line (paper Fig. 7).
- pick-place (the grasp lifecycle): the controller's mode with the operator's requests, the
  squeeze target and the pads' true normal forces, the box's height and the plates' gap.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.metrics import limit_joint  # noqa: E402
from sim.runner import Log  # noqa: E402
from sim.scenarios import Scenario  # noqa: E402

JOINT_COLORS = plt.get_cmap("tab10").colors[:7]


def _shade(ax, log: Log, mask: np.ndarray, color: str, label: str | None) -> None:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for i, (a, b) in enumerate(zip(edges[0::2], edges[1::2])):
        ax.axvspan(
            log.t[a], log.t[min(b, len(log.t) - 1)], color=color, alpha=0.15, lw=0, label=label if i == 0 else None
        )


def _events(ax, log: Log, scenario: Scenario) -> None:
    for lp in scenario.schedule.loads:
        if lp.at <= log.t[-1]:
            ax.axvline(lp.at, color="0.4", lw=0.8, ls=":")
            ax.annotate(
                f"+{lp.load.split('_')[1]}",
                (lp.at, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -12),
                textcoords="offset points",
                fontsize=8,
                color="0.3",
            )
    h = scenario.schedule.handover
    if h.release <= log.t[-1]:
        ax.axvline(h.release, color="0.6", lw=0.8, ls=":")


def fig3(log: Log, scenario: Scenario, path: Path) -> None:
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(log.t, log.internal_force, color="tab:blue", lw=1.2, label=r"$W_{r,x}$ (controller)")
    if np.isfinite(log.internal_force_target).any():
        ax.plot(log.t, log.internal_force_target, color="tab:red", lw=1.2, ls="--", label=r"$W^*_{r,dx}$ target")
    ax.plot(log.t, log.grip_force.mean(axis=1), color="k", lw=0.8, ls=":", label="true pad normal force")
    _events(ax, log, scenario)
    ax.set_ylabel("internal force [N]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{scenario.name} ({log.controller}): internal wrench vs target (cf. Fig. 3)")
    k0 = int(np.argmax(log.t >= scenario.schedule.handover.end)) if log.t[-1] >= scenario.schedule.handover.end else 0
    ax2.plot(log.t, np.linalg.norm(log.box_rel - log.box_rel[k0], axis=1) * 1e3, color="tab:brown", lw=1.0)
    ax2.set_ylabel("box slip [mm]")
    ax2.set_xlabel("t [s]")
    for a in (ax, ax2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig5(log: Log, scenario: Scenario, path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    p = (log.box_pos - log.box_pos[0]) * 1e3
    for i, (c, name) in enumerate(zip(("tab:red", "tab:green", "tab:blue"), "xyz")):
        axes[0].plot(log.t, p[:, i], color=c, lw=1.0, label=name)
    axes[0].set_ylabel("object position [mm]")
    axes[0].legend(loc="upper left", fontsize=8, ncol=3)
    for row, (side, sl) in enumerate((("left", slice(0, 7)), ("right", slice(7, 14))), start=1):
        ax = axes[row]
        for j in range(7):
            ax.plot(log.t, log.tau_l_hat[:, sl][:, j], color=JOINT_COLORS[j], lw=1.0, label=f"j{j + 1}")
            ax.plot(log.t, log.tau_l_true[:, sl][:, j], color=JOINT_COLORS[j], lw=0.7, ls="--")
        ax.set_ylabel(rf"{side} $\hat\tau_l$ [N m]")
    axes[1].legend(loc="upper left", fontsize=7, ncol=7, title="estimated (solid), applied (dashed)", title_fontsize=7)
    for i, ax in enumerate(axes):
        _shade(ax, log, log.box_push, "tab:orange", "box push" if i == 0 else None)
        _shade(ax, log, log.arm_push, "tab:purple", "arm push" if i == 0 else None)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8, ncol=5)
    axes[0].set_title(f"{scenario.name} ({log.controller}): object position and external joint torques (cf. Fig. 5)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig7(log: Log, scenario: Scenario, path: Path) -> None:
    from sim import robot

    fig, ax = plt.subplots(figsize=(7, 4))
    joints = robot.active().joints
    for j in range(7):
        ax.plot(log.t, log.q[:, j], color=JOINT_COLORS[j], lw=1.2, label=joints[j])
    j6, name = limit_joint()
    ax.axhline(log.q_limits[j6, 1], color="red", ls="--", lw=1.2, label=f"{name} upper limit")
    _shade(ax, log, log.arm_push, "tab:purple", "arm push")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("joint position [rad]")
    ax.set_title(f"{scenario.name} ({log.controller}): left arm joint positions (cf. Fig. 7)")
    ax.legend(loc="best", fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pick_place(log: Log, scenario: Scenario, path: Path) -> None:
    from codegen.control.grasp_modes import MODES

    fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True, gridspec_kw={"height_ratios": [1.2, 2, 1.5, 1.5]})
    ax = axes[0]
    ax.step(log.t, log.mode, where="post", color="k", lw=1.2)
    ax.set_yticks(range(len(MODES)), MODES, fontsize=7)
    ax.set_ylabel("mode")
    for r in scenario.operator:
        if r.at <= log.t[-1]:
            for a in axes:
                a.axvline(r.at, color="0.6", lw=0.8, ls=":")
            ax.annotate(r.request, (r.at, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -9),
                        textcoords="offset points", fontsize=7, color="0.3")  # fmt: skip
    ax = axes[1]
    ax.plot(log.t, log.internal_force_target, color="tab:red", lw=1.2, ls="--", label=r"squeeze target $W^*_{r,dx}$")
    ax.plot(log.t, log.grip_force[:, 0], color="tab:blue", lw=1.0, label="left pad force (true)")
    ax.plot(log.t, log.grip_force[:, 1], color="tab:green", lw=1.0, ls=":", label="right pad force (true)")
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper right", fontsize=7)
    axes[2].plot(log.t, (log.box_pos[:, 2] - log.box_pos[0, 2]) * 1e3, color="tab:brown", lw=1.2)
    axes[2].set_ylabel("box height [mm]")
    axes[3].plot(log.t, log.plate_gap * 1e3, color="tab:purple", lw=1.2)
    axes[3].set_ylabel("plate gap [mm]")
    axes[3].set_xlabel("t [s]")
    for a in axes:
        _shade(a, log, log.box_push, "tab:orange", None)
        _shade(a, log, log.arm_push, "tab:purple", None)
        a.grid(alpha=0.3)
    axes[0].set_title(f"{scenario.name} ({log.controller}): modes, squeeze, box height, plate gap")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


FIGURES = {"fig3": fig3, "fig5": fig5, "fig7": fig7, "pick-place": pick_place}


def plot(log: Log, scenario: Scenario, path: Path | str) -> Path:
    """Write the scenario's figure of this run to `path` (PNG); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FIGURES[scenario.figure](log, scenario, path)
    return path
