"""Specs are handed to codegen/ by reference, "MODULE:FUNCTION" (codegen never looks one up)."""

from __future__ import annotations

import importlib


def spec_from_reference(ref: str):
    """Imports MODULE and returns FUNCTION(): the spec it builds."""
    module, _, attr = ref.partition(":")
    if not attr:
        raise SystemExit(f"spec reference {ref!r} must be MODULE:FUNCTION")
    return getattr(importlib.import_module(module), attr)()
