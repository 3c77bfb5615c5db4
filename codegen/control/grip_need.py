"""The squeeze the plates need for what they carry now, from the measured contact wrenches.

QP (9) plans the contact wrenches for the object wrench W_a; it keeps each plate's tangential
force and torsion inside the safe cone separately, (9d) and (9e), with the torsion it chooses
(none). What the plates carry can differ: a pull on one arm twists its plate about the normal and
the box resists through the pads. The corners of a pad carry the sliding and the twisting at once,
so a plate holds while

    |f_t| / mu + |m_n| / lam <= f_n        (contact frame: x the normal, f_n = -f_x)

(measured in MuJoCo, push-arm at 2x: 1.96 N shear and 0.065 N m torsion on 13.4 N slip against
the true 0.2 and 0.0133 m, 9.8 + 4.9 > 13.4, with (9d) at 75 % and (9e) at 37 %). Each plate's
need less its normal force is what the squeeze lacks: the squeeze then needed is

    need = W_r,x + max_i (|f_t,i| / mu + |m_n,i| / lam - f_n,i)

low-passed over squeeze_filter_s (sensor noise), one value per plate. The target is then at least
this (squeeze_for_measured = 1).

Off by default, by measurement (generated C, MuJoCo, quick envelope runs): once the internal
torsion is force-controlled (K_r = 0, B_r = 0.25 N m s/rad about the normal, so the plates follow
the arm's twist instead of fighting it through the box) 2x arm pulls slip 0.01-0.03 mm without it.
With it the squeeze rises with the F/T biases (optimized, typical noise: +1.1-1.8 N per phase)
and with latency it feeds on the oscillation it measures (5 ms: 78.6 N in the first load phase,
the plates' limit is 80 N; push-both then loses contact), while at 10 ms it is what holds the
box (push-both: 0.06 mm of slip against 11.3 mm).
"""

from __future__ import annotations

import casadi as ca

from codegen.control.low_pass import low_pass


def grip_need(W_c, W_r_x, x: dict, p: dict, dt: float) -> dict:
    """The next need_f (2, per plate, low-passed) and `need` [N], the squeeze the measured
    contact wrenches W_c (12, contact frames) need, from the measured squeeze W_r,x [N]."""
    lacks = []
    for k in (0, 6):
        f_n, f_t, m_n = -W_c[k], ca.sqrt(W_c[k + 1] ** 2 + W_c[k + 2] ** 2), ca.fabs(W_c[k + 3])
        lacks.append(f_t / p["mu"] + m_n / ca.fmax(p["lam"], 1e-9) - f_n)
    need_f = low_pass(x["need_f"], ca.vertcat(*lacks), p["squeeze_filter_s"], dt)
    return {"need_f": need_f, "need": W_r_x + ca.mmax(need_f)}
