"""The paper's controller, eqs. (3)-(16), as casadi Functions of (input, state, params)."""
