"""The MuJoCo plant of the WalkerX clamping experiments: sensors, disturbances, scenarios,
metrics and plots, driven through one controller interface (sim/controller.py)."""
