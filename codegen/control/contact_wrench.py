"""Contact wrenches from the wrist F/T sensors.

A sensor reports the wrench the environment applies to its end effector (plate weight
compensated), reduced to the sensor origin, in sensor axes: [f_s; m_s]. The plate applies the
opposite to the object; moved to the contact point and into contact axes that is W_i.
"""

from __future__ import annotations

import casadi as ca


def contact_wrench(ft_wrench, p_s, R_s, p_c, R_c):
    """W_i [f; m] in the contact frame (6) and the same wrench in base axes at the contact point."""
    f = R_s @ ft_wrench[0:3]
    m = R_s @ ft_wrench[3:6] + ca.cross(p_s - p_c, f)
    W_base = -ca.vertcat(f, m)
    W_contact = ca.vertcat(R_c.T @ W_base[0:3], R_c.T @ W_base[3:6])
    return W_contact, W_base
