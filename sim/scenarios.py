"""The paper's six scenarios (its Figs. 3, 5 and 7; tests/test_sim_outcomes.py checks their
outcomes), with their schedules and durations, and three more that campaigns use (both arms
pulled at once, pushes during the load steps).

Every scenario starts the same way (the initial grasp): the plates start on the box faces
with no squeeze and the box on its hand-over weld; the controller builds up its squeeze over
`SQUEEZE` s; the box is released and its weight fades in over `HANDOVER_RAMP` s; the grip then
settles until `FIRST_EVENT`, before any load or disturbance comes.

| name | what happens |
| --- | --- |
| constant-12n | W*_r,dx fixed at 12 N; 800 g stacked at 3 s, 200 g at 6 s (expected: slips after 800 g) |
| optimized | same loads, W*_r,dx from the friction QP (expected: holds through 1.4 kg) |
| push-box | 5 N push and pull on the box along z, x, y in turn (box follows, tau_l_hat small) |
| push-arm | 20 N pulls up and down on the forearms and upper arms (box still, tau_l_hat large) |
| push-both | box pushes and arm pulls at the same time |
| joint-limit | a pull on the left arm along the self-motion that drives a joint onto its limit (WalkerX: left_j6) |
| push-arms-same | 20 N pulls on both forearms at once, up together, then down together |
| push-arms-opposite | 20 N pulls on both forearms at once, left up with right down, then the reverse |
| loads-push | the optimized loads, each set down during a 5 N downward push on the box |
| pick-place | from open hands (5 cm each side), the box on the table: GRASP, LIFT 5 cm, hold 3 s, PLACE, RELEASE |

The arm pulls push the robot's forearms and upper arms (models/<robot>/sim_robot.py `links`).

pick-place is the whole task from open hands instead: the controller starts in OPEN, the box
rests on the table, and an operator's requests (sim/operator.py) drive the modes.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

from sim import robot as robots
from sim.disturbances import Handover, LoadPlacement, Pulse, Push, Schedule
from sim.operator import OperatorRequest, contact_poses

SQUEEZE = 1.0  # [s] squeeze build-up, box on its weld
HANDOVER_RAMP = 0.5  # [s] the box's weight fades in after the release
FIRST_EVENT = 2.0  # [s] no load or disturbance before this
HANDOVER = Handover(release=SQUEEZE, ramp=HANDOVER_RAMP)
HOLD_FROM = HANDOVER.end  # the box hangs on the grip alone from here


class UnknownScenarioError(ValueError):
    """No scenario of that name; the message lists the known ones."""


@dataclass(frozen=True)
class ControllerSettings:
    """What a scenario asks of the controller (every backend reads these).

    internal_force: 'optimized' (W*_r,dx from the friction QP (9)) or 'constant'.
    internal_force_n: the constant W*_r,dx [N] when internal_force == 'constant'.
    mu, lam: the friction coefficients the controller assumes (safe values; the true ones in the
    scene are 0.2 and 0.0133 m). squeeze_s: time over which the squeeze is to build up [s].
    K_j: the joint-admittance stiffness (14) for every joint [N m/rad]; None keeps the spec's.
    start_clamped: 1 the controller starts in CLAMP on the box between its plates (the paper's
    scenarios, with the hand-over), 0 in OPEN (a grasp from open hands).
    params: ((spec field name, value), ...) set last, over everything above (a variant's --set).
    """

    internal_force: str = "optimized"
    internal_force_n: float = 12.0
    mu: float = 0.15
    lam: float = 0.01
    squeeze_s: float = SQUEEZE
    K_j: float | None = None
    start_clamped: int = 1
    params: tuple = ()


@dataclass(frozen=True)
class Phase:
    """A named interval of the run [start, end) [s]; the metrics report per phase."""

    name: str
    start: float
    end: float


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float  # [s]
    schedule: Schedule
    phases: tuple[Phase, ...]
    figure: str  # 'fig3', 'fig5', 'fig7' or 'pick-place': the plot style of this scenario
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    # None: the hand-over start (plates on the box, the box on its weld); a distance [m]: the
    # plates that far out from the box faces, the box resting on the table, no weld.
    start_opening: float | None = None
    operator: tuple[OperatorRequest, ...] = ()


def _start_phases(first_event: float = FIRST_EVENT) -> tuple[Phase, ...]:
    return (
        Phase("squeeze", 0.0, SQUEEZE),
        Phase("handover", SQUEEZE, HOLD_FROM),
        Phase("settle", HOLD_FROM, first_event),
    )


# Load stacking: 800 g at 3 s, then 200 g on top of it at 6 s.
LOAD_800_AT, LOAD_200_AT, LOAD_END = 3.0, 6.0, 9.0


def _loads(name: str, description: str, settings: ControllerSettings) -> Scenario:
    schedule = Schedule(
        HANDOVER,
        loads=(
            LoadPlacement("load_800g", "object", LOAD_800_AT),
            LoadPlacement("load_200g", "load_800g", LOAD_200_AT),
        ),
    )
    phases = (
        Phase("squeeze", 0.0, SQUEEZE),
        Phase("handover", SQUEEZE, HOLD_FROM),
        Phase("box_0.4kg", HOLD_FROM, LOAD_800_AT),
        Phase("box_1.2kg", LOAD_800_AT, LOAD_200_AT),
        Phase("box_1.4kg", LOAD_200_AT, LOAD_END),
    )
    return Scenario(name, description, LOAD_END, schedule, phases, "fig3", settings)


def _pulses(start: float, n: int, ramp: float, hold: float, gap: float) -> list[Pulse]:
    out, t = [], start
    for _ in range(n):
        p = Pulse(t, ramp, hold)
        out.append(p)
        t = p.end + gap
    return out


# Pushes by hand: a few newtons on the box, a firm pull on an arm, each building up over a
# fraction of a second (raised-cosine ramps). Quicker ramps accelerate the plates, and the wrist
# sensors then read the plates' inertia as contact force (a limit of (13) with wrist F/T).
BOX_PUSH_N = 5.0  # [N]
ARM_PUSH_N = 20.0  # [N]
BOX_RAMP = 0.3  # [s] ramps of the box pushes (push-box)
ARM_RAMP = 0.5  # [s] ramps of the arm pulls (and of the box pushes inside them in push-both)


def _box_pushes(pulses: list[Pulse], axes: str) -> list[Push]:
    """One pulse per entry of `axes` ('z', 'x', 'y', '-z', ...), on the box centre."""
    out = []
    for pulse, ax in zip(pulses, axes.split()):
        sign = -1.0 if ax.startswith("-") else 1.0
        w = [0.0] * 6
        w["xyz".index(ax[-1])] = sign * BOX_PUSH_N
        out.append(Push("object", tuple(w), pulse, "box", label=f"box {ax}"))
    return out


# Arm pulls (Fig. 4b: "pull the robot arms up and down"): forearms and upper arms (the robot's
# links of those roles, models/sim_robot.py; WalkerX: links 5 and 3).
_ARM_CASES = (
    ("left_forearm", 1.0, "left forearm up"),
    ("left_forearm", -1.0, "left forearm down"),
    ("right_forearm", 1.0, "right forearm up"),
    ("right_forearm", -1.0, "right forearm down"),
    ("left_upper_arm", 1.0, "left upper arm up"),
    ("right_upper_arm", -1.0, "right upper arm down"),
)


def _arm_pushes(robot, pulses: list[Pulse], cases=_ARM_CASES) -> list[Push]:
    return [
        Push(robot.links[role], (0.0, 0.0, sign * ARM_PUSH_N, 0.0, 0.0, 0.0), pulse, "arm", label=label)
        for pulse, (role, sign, label) in zip(pulses, cases)
    ]


def _push_box() -> Scenario:
    pulses = _pulses(FIRST_EVENT, 6, BOX_RAMP, 0.5, 0.3)
    pushes = _box_pushes(pulses, "z -z x -x y -y")
    end = pulses[-1].end + 1.0
    phases = _start_phases() + tuple(
        Phase(f"push_{ax}", pulses[2 * i].start, pulses[2 * i + 1].end) for i, ax in enumerate("zxy")
    )
    return Scenario(
        "push-box",
        "5 N push and pull on the box along z, x, y (box follows, tau_l_hat small)",
        end,
        Schedule(HANDOVER, pushes=tuple(pushes)),
        phases,
        "fig5",
    )


def _push_arm(robot) -> Scenario:
    pulses = _pulses(FIRST_EVENT, 6, ARM_RAMP, 0.6, 0.3)
    pushes = _arm_pushes(robot, pulses)
    end = pulses[-1].end + 1.0
    phases = _start_phases() + (Phase("arm_pushes", pulses[0].start, pulses[-1].end),)
    return Scenario(
        "push-arm",
        "20 N pulls up and down on forearms and upper arms (box still, tau_l_hat large)",
        end,
        Schedule(HANDOVER, pushes=tuple(pushes)),
        phases,
        "fig5",
    )


def _push_both(robot) -> Scenario:
    pulses = _pulses(FIRST_EVENT, 3, ARM_RAMP, 0.9, 0.5)
    arm = _arm_pushes(robot, pulses, (_ARM_CASES[0], _ARM_CASES[3], _ARM_CASES[4]))
    # The box pushes start 0.25 s after the arm pulls and end 0.25 s before them.
    box = _box_pushes([Pulse(p.start + 0.25, p.ramp, p.hold - 0.5) for p in pulses], "z x y")
    end = pulses[-1].end + 1.0
    phases = _start_phases() + (Phase("both_pushes", pulses[0].start, pulses[-1].end),)
    return Scenario(
        "push-both",
        "box pushes (z, x, y) and arm pulls at the same time (each responds separately)",
        end,
        Schedule(HANDOVER, pushes=tuple(arm + box)),
        phases,
        "fig5",
    )


def _pull_both_arms(robot, name: str, opposite: bool) -> Scenario:
    # Both forearms pulled at once: up together then down together, or in opposite
    # directions (left up with right down, then the reverse): the arms then try to shear the box.
    pulses = _pulses(FIRST_EVENT, 2, ARM_RAMP, 0.6, 0.5)
    pushes = []
    for pulse, sign in zip(pulses, (1.0, -1.0)):
        for side, s in (("left", sign), ("right", -sign if opposite else sign)):
            label = f"{side} forearm {'up' if s > 0 else 'down'}"
            w = (0.0, 0.0, s * ARM_PUSH_N, 0.0, 0.0, 0.0)
            pushes.append(Push(robot.links[f"{side}_forearm"], w, pulse, "arm", label=label))
    phases = _start_phases() + (Phase("arm_pushes", pulses[0].start, pulses[-1].end),)
    how = "in opposite directions" if opposite else "in the same direction"
    return Scenario(
        name,
        f"20 N pulls on both forearms at once, {how}, up then down (box barely moves)",
        pulses[-1].end + 1.0,
        Schedule(HANDOVER, pushes=tuple(pushes)),
        phases,
        "fig5",
    )


def _loads_push() -> Scenario:
    # The optimized scenario's loads, each set down while a 5 N downward push on the box starts:
    # the squeeze must rise for the weight and the push at once.
    s = _loads("loads-push", "", ControllerSettings(internal_force="optimized"))
    pushes = _box_pushes([Pulse(at, BOX_RAMP, 0.5) for at in (LOAD_800_AT, LOAD_200_AT)], "-z -z")
    return dataclasses.replace(
        s,
        description="the optimized loads, each set down during a 5 N downward box push",
        schedule=dataclasses.replace(s.schedule, pushes=tuple(pushes)),
    )


def _joint_limit(robot) -> Scenario:
    # An outward pull on the redundant left arm (WalkerX: at the elbow, link 4's origin): its
    # self-motion at the grasp drives one joint to its limit (the robot's JointLimitPull says
    # which and why, models/<robot>/sim_robot.py). With the scenario's low K_j the joint
    # admittance's equilibrium lies past the limit: the HQP's bounds stop the joint on it (Fig. 7).
    pull = robot.joint_limit
    pulse = Pulse(FIRST_EVENT, 2.0, 5.0)
    f = tuple(pull.force_n * c for c in pull.direction)
    push = Push(pull.link, (*f, 0.0, 0.0, 0.0), pulse, "arm", point=(0.0, 0.0, 0.0), label="left elbow outwards")
    phases = _start_phases() + (Phase("arm_push", pulse.start, pulse.end),)
    return Scenario(
        "joint-limit",
        f"{pull.force_n:g} N outward pull on the left arm, K_j = {pull.stiffness:g} N m/rad: {pull.joint} reaches"
        " but never exceeds its upper limit",
        pulse.end + 1.0,
        Schedule(HANDOVER, pushes=(push,)),
        phases,
        "fig7",
        ControllerSettings(K_j=pull.stiffness),
    )


# pick-place: the whole task from open hands, the operator deciding when.
PICK_OPENING = 0.05  # [m] each plate from its box face at the start
PREGRASP_OPENING = 0.012  # [m] the pre-grasp poses, each plate from its face
LIFT_M = 0.05  # [m]
PICK_GRASP_AT, PICK_LIFT_AT, PICK_PLACE_AT, PICK_RELEASE_AT, PICK_END = 0.2, 2.5, 8.3, 11.0, 13.5
NO_HANDOVER = Handover(release=0.0, ramp=0.0)  # the box is free from the start


def _pick_place(robot) -> Scenario:
    operator = (
        OperatorRequest(PICK_GRASP_AT, "GRASP", pregrasp=contact_poses(PREGRASP_OPENING)),
        OperatorRequest(PICK_LIFT_AT, "LIFT", move_offset=(0.0, 0.0, LIFT_M)),
        OperatorRequest(PICK_PLACE_AT, "PLACE", move_offset=(0.0, 0.0, -LIFT_M)),
        OperatorRequest(PICK_RELEASE_AT, "RELEASE"),
    )
    hold_from = 5.0  # the lift's profile (2.3 s at the spec's move_speed) is over
    box = _box_pushes([Pulse(hold_from + 0.2, BOX_RAMP, 0.5)], "x")
    arm = _arm_pushes(robot, [Pulse(hold_from + 1.5, ARM_RAMP, 0.5)], (_ARM_CASES[0],))
    phases = (
        Phase("grasp", PICK_GRASP_AT, PICK_LIFT_AT),
        Phase("lift", PICK_LIFT_AT, hold_from),
        Phase("hold", hold_from, PICK_PLACE_AT),
        Phase("place", PICK_PLACE_AT, PICK_RELEASE_AT),
        Phase("release", PICK_RELEASE_AT, PICK_END),
    )
    return Scenario(
        "pick-place",
        "from open hands: GRASP, LIFT 5 cm, hold 3 s with a 5 N box push and a 20 N arm pull, PLACE, RELEASE",
        PICK_END,
        Schedule(NO_HANDOVER, pushes=tuple(box + arm)),
        phases,
        "pick-place",
        ControllerSettings(start_clamped=0),
        start_opening=PICK_OPENING,
        operator=operator,
    )


def _build(robot) -> dict[str, Scenario]:
    out = (
        _loads(
            "constant-12n",
            "400 g box, W*_r,dx fixed at 12 N; +800 g at 3 s, +200 g at 6 s (slips after 800 g)",
            ControllerSettings(internal_force="constant", internal_force_n=12.0),
        ),
        _loads(
            "optimized",
            "same loads, W*_r,dx from the friction QP, mu 0.15, lambda 0.01 (holds through 1.4 kg)",
            ControllerSettings(internal_force="optimized"),
        ),
        _push_box(),
        _push_arm(robot),
        _push_both(robot),
        _joint_limit(robot) if robot.joint_limit is not None else None,
        _pull_both_arms(robot, "push-arms-same", opposite=False),
        _pull_both_arms(robot, "push-arms-opposite", opposite=True),
        _loads_push(),
        _pick_place(robot),
    )
    return {s.name: s for s in out if s is not None}


# Every scenario's name (the command line's choices, before a robot is chosen); a robot without a
# joint-limit pull has all but joint-limit (tests/test_sim_scenarios.py checks WalkerX has these).
NAMES = (
    "constant-12n",
    "optimized",
    "push-box",
    "push-arm",
    "push-both",
    "joint-limit",
    "push-arms-same",
    "push-arms-opposite",
    "loads-push",
    "pick-place",
)


@functools.cache
def _for_robot(name: str) -> dict[str, Scenario]:
    return _build(robots.load(name))


class _Scenarios(Mapping):
    """name -> Scenario of the active robot (sim/robot.py), built on first use: the pushed links,
    the joint-limit pull and the pick-place poses are the robot's."""

    def _current(self) -> dict[str, Scenario]:
        return _for_robot(robots.active().name)

    def __getitem__(self, name: str) -> Scenario:
        return self._current()[name]

    def __iter__(self):
        return iter(self._current())

    def __len__(self) -> int:
        return len(self._current())


SCENARIOS: Mapping[str, Scenario] = _Scenarios()


def get(name: str) -> Scenario:
    """The scenario called `name`; UnknownScenarioError names the known ones."""
    if name not in SCENARIOS:
        raise UnknownScenarioError(f"unknown scenario {name!r}; choose from: {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


def with_schedule(scenario: Scenario, schedule: Schedule, duration: float) -> Scenario:
    """`scenario` (its controller settings) with another schedule and duration [s] (a soak's
    random one, sim/soak.py); phases: the start phases, then 'schedule' from FIRST_EVENT on."""
    return Scenario(
        f"{scenario.name}+schedule",
        f"{scenario.name} with a given schedule of {len(schedule.pushes)} pushes and {len(schedule.loads)} loads",
        float(duration),
        schedule,
        _start_phases() + (Phase("schedule", FIRST_EVENT, float(duration)),),
        scenario.figure,
        scenario.controller,
    )


def with_variant(scenario: Scenario, variant) -> Scenario:
    """`scenario` with a Variant's pushes (scaled, redirected) and controller parameters; the
    world's changes (friction, box mass, latency) are the runner's (runner.run(variant=...))."""
    settings = dataclasses.replace(scenario.controller, params=scenario.controller.params + variant.params)
    return dataclasses.replace(scenario, schedule=variant.schedule(scenario.schedule), controller=settings)
