"""Spec -> casadi Functions -> generated C. Imports nothing from models/ or sim/: specs are passed in."""
