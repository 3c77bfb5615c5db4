"""The deploy bundle for the robot PC (`make bundle`)."""
