"""Baxter (example-robot-data) clamping a box between its two grippers: spec, scene, descriptor."""
