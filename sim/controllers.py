"""The controller backends a scenario can run against: name -> factory(scenario) -> Controller.

Entries are "module:function" strings, imported only when chosen, so listing the names costs
nothing and a backend's dependencies (a built shared library, an FMU) are needed only when it
runs. `register()` adds one at run time (tests, experiments).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from sim.controller import Controller

_REGISTRY: dict[str, str | Callable] = {
    "reference": "sim.paper_controller:make_reference",  # the paper's controller, Python + qpOASES
    "c": "sim.paper_controller:make_c",  # the same, generated C through build/runtime/libctl.so
    "fmu": "sim.fmu_controller:make_fmu",  # the same C as `c`, through the FMI 2.0 FMU (build/fmu, make fmu)
    "hold": "sim.hold:make_hold",  # position-hold baseline, not the paper's controller
}
PREFERRED_DEFAULT = ("reference", "hold")


class UnknownControllerError(ValueError):
    """No backend of that name; the message lists the known ones."""


def names() -> list[str]:
    return list(_REGISTRY)


def default() -> str:
    """The backend `sim run` uses without --controller: the Python reference once registered."""
    return next(n for n in PREFERRED_DEFAULT if n in _REGISTRY)


def register(name: str, factory: str | Callable) -> None:
    """Add or replace a backend: factory is a callable(scenario) or a 'module:function' string."""
    _REGISTRY[name] = factory


def make(name: str, scenario) -> Controller:
    """A fresh controller `name` configured for `scenario`."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise UnknownControllerError(f"unknown controller {name!r}; choose from: {', '.join(_REGISTRY)}") from None
    if isinstance(factory, str):
        module, _, func = factory.partition(":")
        factory = getattr(importlib.import_module(module), func)
    return factory(scenario)
