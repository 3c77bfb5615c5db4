"""Two UR5 arms (example-robot-data) facing each other across a box: RobotSpec and controller spec."""
