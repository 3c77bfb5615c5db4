"""runtime_c/rt/safety.c: the checks, the safe-hold state machine and the command filter."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from runtime_fixtures import N, RtSafeCommand, RtState, ctl_types, rt_lib

from codegen.control.signals import output_layout

STARTUP, RUN, HOLD, STOPPED = range(4)
MODE_RUN, MODE_HOLD, MODE_STOP, MODE_BRAKE = range(4)
U_DQ, U_TAU, U_WRENCH = 14, 28, 42
CTL_LEVEL1_FAILED, CTL_INPUT_NOT_FINITE = 4, 6
Q_MIN = np.array([-3.14, -0.1, -2.01, -2.36, -2.45, -0.8, -0.87, -3.14, -1.66, -2.01, -2.36, -2.45, -0.8, -0.87])
Q_MAX = np.array([0.87, 1.66, 2.01, 0.0, 2.45, 0.8, 0.87, 0.87, 0.1, 2.01, 0.0, 2.45, 0.8, 0.87])
V_MAX = 3.0
DT = 1e-3


class Safety:
    """An RtSafety over an RtConfig set up by field names (as the config file would)."""

    def __init__(self, **settings):
        self.lib = lib = rt_lib()
        self.cfg = ctypes.create_string_buffer(lib.rt_config_size())
        lib.rt_config_defaults(self.cfg)
        settings = {"hold_s": 0.005, "stop_cycles": 3, **settings}
        err = ctypes.create_string_buffer(400)
        for k, v in settings.items():
            assert lib.rt_config_set(self.cfg, k.encode(), str(v).encode(), err, 400) == 0, err.value
        assert lib.rt_config_validate(self.cfg, err, 400) == 0, err.value
        self.s = ctypes.create_string_buffer(lib.rt_safety_size())
        lib.rt_safety_init(self.s, self.cfg)
        self.Input, self.Output = ctl_types()
        self.cycle = 0
        self.seq, self.t_ns = 0, 0

    @property
    def state(self) -> int:
        return self.lib.rt_safety_state(self.s)

    @property
    def reason(self) -> str:
        return self.lib.rt_safety_reason_name(self.lib.rt_safety_reason(self.s)).decode()

    @property
    def channel(self) -> int:
        return self.lib.rt_safety_channel(self.s)

    def describe(self, k: int) -> str:
        """Transition k as the runtime prints it."""
        buf = ctypes.create_string_buffer(400)
        self.lib.rt_safety_describe(self.s, k, buf, 400)
        return buf.value.decode()

    def input(self, joints=None, wrench=None, **channels) -> ctypes.Structure:
        """joints: (14,) q (default mid-range); wrench (2, 6); channels: name=(index, value)."""
        inp = self.Input()
        inp.q[:] = 0.5 * (Q_MIN + Q_MAX) if joints is None else joints
        w = np.zeros((2, 6)) if wrench is None else np.asarray(wrench, float)
        inp.wrench[0][:], inp.wrench[1][:] = w[0], w[1]
        for name, (i, v) in channels.items():
            getattr(inp, name)[i] = v
        return inp

    def feed(self, inp, flags: int = 1, periods: int = 1, dt_ns: int | None = None) -> int:
        """One fresh state: `periods` seqs after the last one, sampled dt_ns later (default
        periods ms), robot_flags `flags` (bit 0: servos enabled)."""
        self.lib.rt_safety_begin_cycle(self.s, self.cycle)
        self.cycle += 1
        self.seq += periods
        self.t_ns += periods * 1_000_000 if dt_ns is None else dt_ns
        st = RtState(seq=self.seq, t_sample_ns=self.t_ns, t_send_ns=self.t_ns, robot_flags=flags, input=inp)
        return self.lib.rt_safety_check_input(self.s, ctypes.byref(st))

    def output(self, q_cmd=None, dq_cmd=None, status=0, qp=(0, 0, 0), armed=1.0):
        out = self.Output()
        out.q_cmd[:] = 0.5 * (Q_MIN + Q_MAX) if q_cmd is None else q_cmd
        out.dq_cmd[:] = np.zeros(N) if dq_cmd is None else dq_cmd
        out.status, out.bad_input_index = status, -1
        out.qp_status[:] = qp
        out.y[output_layout(N).offset("grasp_armed")] = armed  # the grasp established
        return out

    def step(self, out=None) -> RtSafeCommand:
        """check_output (if out) and the filtered command of the cycle."""
        if out is not None:
            self.lib.rt_safety_check_output(self.s, ctypes.byref(out))
        cmd = RtSafeCommand()
        stepped = out is not None and self.state == RUN
        self.lib.rt_safety_command(self.s, ctypes.byref(out) if stepped else None, ctypes.byref(cmd))
        return cmd

    def done(self) -> bool:
        return bool(self.lib.rt_safety_done(self.s))


def _running(**settings) -> Safety:
    s = Safety(**settings)
    assert s.state == STARTUP
    assert s.feed(s.input()) == 1
    assert s.state == RUN and s.reason == "none"
    return s


def test_first_good_state_starts_and_nan_in_a_wrench_holds_then_stops():
    s = _running()
    for _ in range(3):
        assert s.feed(s.input()) == 1
        cmd = s.step(s.output())
        assert cmd.mode == MODE_RUN
    last = np.array(cmd.q_cmd)
    w = np.zeros((2, 6))
    w[1, 2] = np.nan
    assert s.feed(s.input(wrench=w)) == 0
    assert (s.state, s.reason, s.channel) == (HOLD, "sensor_not_finite", U_WRENCH + 8)
    assert "wrench[1][2] (right F/T fz)" in s.describe(1) and "run -> hold" in s.describe(1)
    modes = []
    for _ in range(10):
        cmd = s.step(None)
        modes.append(cmd.mode)
        np.testing.assert_array_equal(np.array(cmd.q_cmd), last)  # the last safe position ...
        assert not np.any(np.array(cmd.dq_cmd))  # ... at rest
        if s.done():
            break
    assert modes == [MODE_HOLD] * 5 + [MODE_STOP] * 3  # hold_s = 5 ms, then stop_cycles = 3 stops
    assert s.state == STOPPED and s.reason == "sensor_not_finite"  # latched


@pytest.mark.parametrize(
    "channel, index, value, flat",
    [
        ("q", 3, 0.2, 3),  # q_max[3] = 0 plus the 0.05 rad margin
        ("dq", 5, -11.0, U_DQ + 5),
        ("tau", 13, 301.0, U_TAU + 13),
    ],
)
def test_out_of_range_sensor_values_trip_and_name_the_channel(channel, index, value, flat):
    s = _running()
    assert s.feed(s.input(**{channel: (index, value)})) == 0
    assert (s.state, s.reason, s.channel) == (HOLD, "sensor_out_of_range", flat)


def test_a_wrench_beyond_its_range_trips():
    s = _running(force_max=100)
    w = np.zeros((2, 6))
    w[0, 1] = 100.5
    assert s.feed(s.input(wrench=w)) == 0
    assert (s.reason, s.channel) == ("sensor_out_of_range", U_WRENCH + 1)


def test_a_sensor_repeating_bit_for_bit_trips_after_frozen_cycles():
    s = _running(frozen_cycles=10)
    rng = np.random.default_rng(0)
    frozen = rng.normal(size=6)
    for k in range(10):  # the left F/T repeats (the first of these is new), the rest changes
        w = np.vstack([frozen, rng.normal(size=6)])
        q = 0.5 * (Q_MIN + Q_MAX) + 1e-5 * rng.normal(size=N)  # encoder noise: plausible rates
        assert s.feed(s.input(joints=q, wrench=w)) == 1, k
    assert s.feed(s.input(joints=q + 1e-5, wrench=np.vstack([frozen, rng.normal(size=6)]))) == 0
    assert (s.reason, s.channel) == ("sensor_frozen", U_WRENCH)
    assert "left F/T unchanged for 10 cycles" in s.describe(1)


def test_no_fresh_state_for_stale_cycles_trips():
    s = _running(stale_cycles=5)
    for _ in range(4):
        s.lib.rt_safety_no_input(s.s)
    assert s.state == RUN
    s.feed(s.input())  # a fresh state resets the count
    for _ in range(4):
        s.lib.rt_safety_no_input(s.s)
    assert s.state == RUN
    s.lib.rt_safety_no_input(s.s)
    assert (s.state, s.reason) == (HOLD, "no_fresh_state")


def test_qp_failures_trip_after_qp_fail_cycles_and_level1_at_once():
    s = _running(qp_fail_cycles=3)
    s.step(s.output(qp=(1, 0, 0)))
    s.step(s.output(qp=(0, 0, 4)))  # skipped counts as fine: the count restarts
    s.step(s.output(qp=(0, 0, 3)))
    s.step(s.output(qp=(2, 0, 0)))  # an infeasible friction QP after the grasp has the controller's answer
    s.step(s.output(qp=(1, 0, 0)))
    s.step(s.output(qp=(0, 0, 2)))  # an infeasible level 2 is a failure
    assert s.state == RUN
    s.step(s.output(qp=(1, 0, 0)))
    assert (s.state, s.reason) == (HOLD, "qp_failures")
    s = _running(qp_fail_cycles=3)
    for _ in range(3):  # before the grasp (plates not facing an object) it is a failure
        s.step(s.output(qp=(2, 0, 0), armed=0.0))
    assert (s.state, s.reason) == (HOLD, "qp_failures")
    s = _running()
    s.step(s.output(status=CTL_LEVEL1_FAILED, qp=(0, 3, 4)))
    assert (s.state, s.reason) == (HOLD, "level1_failed")
    s = _running()
    out = s.output(status=CTL_INPUT_NOT_FINITE)
    out.bad_input_index = 7
    s.step(out)
    assert (s.state, s.reason, s.channel) == (HOLD, "controller_input", 7)


def test_a_lost_object_holds_with_its_reason():
    from codegen.control.status import STATUS

    s = _running()
    q_run = 0.5 * (Q_MIN + Q_MAX)
    s.step(s.output(q_cmd=q_run))
    q_loss = q_run + 0.02  # the loss tick's command: from the measured pose, the servos' lead gone
    s.step(s.output(q_cmd=q_loss, status=STATUS["OBJECT_LOST"]))
    assert (s.state, s.reason) == (HOLD, "object_lost")
    # HOLD goes to the loss tick's command at the rate limit (3 rad/s: 3 mrad a cycle), then stays
    q = np.array([np.array(s.step().q_cmd) for _ in range(12)])
    np.testing.assert_allclose(q[0], q_run + 0.006)  # the loss tick took the first step
    np.testing.assert_allclose(q[-1], q_loss)


def test_link_monitor_trips_when_too_many_states_are_missing_in_the_window():
    s = _running(link_window=100, link_loss_max=5)
    for k in range(300):  # one missing state every 25 cycles: at most 4 in any 100
        s.lib.rt_safety_link(s.s, int(k % 25 == 0))
    assert s.state == RUN
    for _ in range(6):
        s.lib.rt_safety_link(s.s, 1)
    assert (s.state, s.reason) == (HOLD, "link_loss")


def test_commands_are_clamped_and_rate_limited_in_every_state():
    s = _running()
    mid = 0.5 * (Q_MIN + Q_MAX)
    far = mid + 10.0  # beyond every upper limit
    prev = mid.copy()
    for _ in range(2000):
        cmd = s.step(s.output(q_cmd=far, dq_cmd=np.full(N, 50.0)))
        q = np.array(cmd.q_cmd)
        assert np.all(q <= Q_MAX) and np.all(q >= Q_MIN)
        assert np.all(np.abs(q - prev) <= V_MAX * DT * (1 + 1e-12))
        assert np.all(np.array(cmd.dq_cmd) == V_MAX)
        prev = q
    np.testing.assert_allclose(prev, Q_MAX)  # it got there, one rate-limited step at a time
    cmd = s.step(s.output(q_cmd=np.full(N, np.nan)))
    assert (s.state, s.reason) == (HOLD, "output_not_finite")
    np.testing.assert_array_equal(np.array(cmd.q_cmd), prev)


def test_later_trips_do_not_change_the_first_reason():
    s = _running()
    s.lib.rt_safety_trip(s.s, 10, -1, 15.0)  # RT_REASON_SIGNAL
    s.lib.rt_safety_trip(s.s, 7, -1, 20.0)
    assert (s.state, s.reason) == (HOLD, "signal")


def test_a_fault_in_the_very_first_state_brakes_without_a_made_up_position():
    """Issue 17, finding 2: the stop commands carried the middle of the limits for the non-finite
    joint, 0.71 rad from the real pose. With no state that passed the checks there is no pose:
    BRAKE, with q_cmd and dq_cmd NaN."""
    s = Safety()
    q = 0.5 * (Q_MIN + Q_MAX)
    q[2] = np.inf
    assert s.feed(s.input(joints=q)) == 0
    assert (s.state, s.reason, s.channel) == (STOPPED, "sensor_not_finite", 2)
    modes = []
    while not s.done():
        cmd = s.step(None)
        modes.append(cmd.mode)
        assert np.all(np.isnan(cmd.q_cmd)) and np.all(np.isnan(cmd.dq_cmd))
    assert modes == [MODE_BRAKE] * 3  # stop_cycles of them, then the runtime exits


def test_a_fault_after_states_with_the_servos_off_stops_at_the_last_measured_pose():
    s = Safety()
    pose = 0.5 * (Q_MIN + Q_MAX) + 0.1
    assert s.feed(s.input(joints=pose), flags=0) == 0 and s.state == STARTUP  # good, servos off
    bad = pose.copy()
    bad[4] = np.nan
    assert s.feed(s.input(joints=bad), flags=0) == 0
    assert (s.state, s.reason) == (STOPPED, "sensor_not_finite")
    cmd = s.step(None)
    assert cmd.mode == MODE_STOP
    np.testing.assert_array_equal(np.array(cmd.q_cmd), pose)  # where the robot was, not a made-up pose
    assert not np.any(np.array(cmd.dq_cmd))


def test_the_servos_enabled_flag_gates_run():
    """Issue 17, finding 3: robot_flags bit 0 was ignored; with flags 0 the runtime ran."""
    s = Safety()
    for _ in range(300):  # a robot streaming with its servos off: wait, however long (start-up times out)
        assert s.feed(s.input(), flags=0) == 0
    assert (s.state, s.reason) == (STARTUP, "none")  # nor frozen: its sensors at rest repeat
    assert s.feed(s.input(), flags=0b11) == 1 and s.state == RUN  # bit 0 set, other bits ignored
    assert s.feed(s.input(), flags=1) == 1
    assert s.feed(s.input(), flags=0b10) == 0
    assert (s.state, s.reason) == (HOLD, "servos_disabled")
    assert "robot_flags = 0x2" in s.describe(1)
    assert s.step(None).mode == MODE_HOLD


def _ramp(s: Safety, q0: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """n states 1 ms apart moving at v [rad/s] with dq = v; returns the last q."""
    q = q0.copy()
    for _ in range(n):
        q = q + v * DT
        assert s.feed(_with_dq(s, q, v)) == 1
    return q


def _with_dq(s: Safety, q, dq) -> ctypes.Structure:
    inp = s.input(joints=q)
    inp.dq[:] = np.broadcast_to(dq, (N,))
    return inp


def test_a_joint_jumping_inside_the_limits_trips_the_rate_check():
    """Issue 17, finding 1: q[3] from -1.887 to +0.03 rad in one sample, dq near 0, inside the
    limits (q_max[3] = 0 plus the 0.05 rad margin), was accepted."""
    s = Safety()
    q = 0.5 * (Q_MIN + Q_MAX)
    q[3] = -1.887
    assert s.feed(s.input(joints=q)) == 1 and s.state == RUN
    assert s.feed(s.input(joints=q)) == 1
    jumped = q.copy()
    jumped[3] = 0.03
    assert s.feed(s.input(joints=jumped)) == 0
    assert (s.state, s.reason, s.channel) == (HOLD, "sensor_rate", 3)
    assert "q[3] (left_j4) moved at 1917 rad/s since the last state" in s.describe(1)


def test_the_rate_check_allows_the_robots_velocity_limit_and_times_the_gaps():
    s = _running()
    q = 0.5 * (Q_MIN + Q_MAX)
    v = np.full(N, V_MAX)  # every joint at the robot's limit, dq agreeing
    q = _ramp(s, q, v, 50)
    # four states lost: the next one is 5 periods (5 ms) later and 5 steps further
    q = q + 5 * v * DT
    assert s.feed(_with_dq(s, q, v), periods=5) == 1
    # the same motion in one period is 5x the limit: beyond q_rate_margin (2)
    q = q + 5 * v * DT
    assert s.feed(_with_dq(s, q, v)) == 0
    assert (s.reason, s.channel) == ("sensor_rate", 0)


def test_a_robot_clock_jumping_ahead_does_not_widen_the_rate_check():
    s = _running()
    q = 0.5 * (Q_MIN + Q_MAX)
    q[5] += 0.1  # 0.1 rad: plausible over 1 s, not over the one period the seqs say
    assert s.feed(s.input(joints=q), dt_ns=1_000_000_000) == 0
    assert (s.reason, s.channel) == ("sensor_rate", 5)


def test_a_dq_that_disagrees_with_the_motion_of_q_trips():
    s = _running()
    q = _ramp(s, 0.5 * (Q_MIN + Q_MAX), np.full(N, 1.0), 20)  # 1 rad/s, dq = 1: fine
    v = np.full(N, 1.0)
    stuck = v.copy()
    stuck[9] = 0.0  # dq[9] reads 0 while q[9] moves at 1 rad/s (well inside the position check)
    assert s.feed(_with_dq(s, q + v * DT, stuck)) == 0
    assert (s.state, s.reason, s.channel) == (HOLD, "sensor_rate", U_DQ + 9)
    assert "dq[9] (right_j3) differs by more than dq_rate_tol = 0.5 rad/s" in s.describe(1)


def test_the_rate_checks_can_be_turned_off():
    s = _running(q_rate_margin=0, dq_rate_tol=0)
    q = 0.5 * (Q_MIN + Q_MAX)
    q[3] += 0.5
    assert s.feed(s.input(joints=q)) == 1 and s.state == RUN
