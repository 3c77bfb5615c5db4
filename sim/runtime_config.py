"""Config files for the runtime process (runtime_c/rt/config.h): a scenario's controller
parameters plus runtime settings, as `field = value` lines.

    text = config_text(scenarios.get("push-both"), sync="lockstep", duration_s=5.0)
    text = config_text(scenarios.get("pick-place"), operator_port=47001)   # the operator's requests

Parameters are written under the names of ctl_param_info with 17 significant digits, so the
runtime's strtod reads back exactly the doubles the in-process `c` backend uses.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from codegen.control.signals import param_values
from sim import robot
from sim.paper_controller import spec_for


def generated_spec_hash(generated: Path | None = None) -> str:
    """The spec hash of the generated code ctl_runtime is built from (its manifest's; None: the
    active robot's generated/<robot>)."""
    generated = robot.active().generated if generated is None else generated
    return json.loads((Path(generated) / "manifest.json").read_text())["spec_hash"]


def _text(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)):  # integer settings refuse "5.0" (config.c)
        return str(int(value))
    return " ".join(repr(float(v)) for v in np.ravel(value))


def config_text(scenario=None, **settings) -> str:
    """The config of `scenario`'s controller parameters (None: the generated defaults) and the
    runtime `settings` (field -> value: str, number or sequence). It names the spec of
    generated/<robot> (`spec_hash`, which ctl_runtime checks) unless settings give another, or
    spec_hash=None to leave the check out."""
    settings = {"spec_hash": generated_spec_hash(), **settings}
    if settings["spec_hash"] is None:
        del settings["spec_hash"]
    lines = ["# written by sim/runtime_config.py", ""]
    lines += [f"{key} = {_text(value)}" for key, value in settings.items()]
    if scenario is not None:
        lines += ["", f"# controller parameters of scenario {scenario.name}"]
        lines += [f"{name} = {_text(value)}" for name, value in param_values(spec_for(scenario)).items()]
    return "\n".join(lines) + "\n"


def write_config(path: Path, scenario=None, **settings) -> Path:
    path = Path(path)
    path.write_text(config_text(scenario, **settings))
    return path
