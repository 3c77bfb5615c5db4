"""The first-order low-pass every filtered signal of the controller uses (one tick of it)."""

from __future__ import annotations

import casadi as ca


def low_pass(prev, value, tau, dt: float):
    """prev moved towards value by dt / tau (tau [s] at least one tick: no overshoot)."""
    return prev + dt / ca.fmax(tau, dt) * (value - prev)
