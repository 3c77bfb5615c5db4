"""Shared fixtures: the WalkerX robot layer is exported once per session (cached in build/)."""

from __future__ import annotations

import pytest

from codegen.robot.functions import load
from models.walkerx.robot import robot_spec


@pytest.fixture(scope="session")
def walkerx_spec():
    return robot_spec()


@pytest.fixture(scope="session")
def walkerx(walkerx_spec):
    return load(walkerx_spec)
