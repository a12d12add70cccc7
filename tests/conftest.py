"""Shared helpers: build scenarios in memory without files."""

from __future__ import annotations

from twin.scenario import LoadedScenario, apply_overrides, validate


def make_scenario(raw: dict, overrides: list[str] | None = None) -> LoadedScenario:
    """Validate a scenario given as a dict (plus ``--set``-style overrides)."""
    raw = apply_overrides(raw, overrides or [])
    raw.setdefault("name", "test")
    return LoadedScenario(scenario=validate(raw, "<test>"), path=None, raw=raw, text="")
