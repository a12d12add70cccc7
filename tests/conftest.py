"""Shared helpers: build scenarios in memory without files."""

from __future__ import annotations

from pathlib import Path

import pytest

from twin.scenario import LoadedScenario, apply_overrides, validate

ROOT = Path(__file__).resolve().parent.parent


def make_scenario(raw: dict, overrides: list[str] | None = None) -> LoadedScenario:
    """Validate a scenario given as a dict (plus ``--set``-style overrides)."""
    raw = apply_overrides(raw, overrides or [])
    raw.setdefault("name", "test")
    return LoadedScenario(scenario=validate(raw, "<test>"), path=None, raw=raw, text="")


@pytest.fixture
def scenario():
    return make_scenario
