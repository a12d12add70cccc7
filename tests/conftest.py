"""Shared helpers: build scenarios in memory without files; the Hypothesis profiles.

Hypothesis profiles: "ci" (the default suite: a fixed, small number of examples, derandomized so every run of the
suite tries the same ones, no deadline since a run's first example compiles) and "slow" (loaded for ``-m slow``, or
with ``HYPOTHESIS_PROFILE=slow``: more examples, random, so each slow run explores new ones).
"""

from __future__ import annotations

import os

from hypothesis import settings

from twin.scenario import LoadedScenario, apply_overrides, validate

settings.register_profile("ci", max_examples=40, derandomize=True, deadline=None, print_blob=True)
settings.register_profile("slow", max_examples=500, derandomize=False, deadline=None, print_blob=True)


def pytest_configure(config):
    marks = config.getoption("markexpr", default="") or ""
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("slow" if marks.strip() == "slow" else "ci"))


def make_scenario(raw: dict, overrides: list[str] | None = None) -> LoadedScenario:
    """Validate a scenario given as a dict (plus ``--set``-style overrides)."""
    raw = apply_overrides(raw, overrides or [])
    raw.setdefault("name", "test")
    return LoadedScenario(scenario=validate(raw, "<test>"), path=None, raw=raw, text="")
