"""Robot models: one Python description per robot, written out as URDF and MJCF."""
