"""The robot layer: Pinocchio templated on casadi::SX, exported as casadi Functions."""
