"""The README stays true to the code it documents."""

from __future__ import annotations

from pathlib import Path

from twin.params import README_MARKERS, parameter_table

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_parameter_table_matches_the_defaults():
    text = README.read_text()
    start = text.index(README_MARKERS[0]) + len(README_MARKERS[0])
    end = text.index(README_MARKERS[1])
    assert text[start:end].strip() == parameter_table().strip(), "regenerate with: python -m twin.params --readme"


def test_readme_opens_with_the_two_commands():
    lines = [line for line in README.read_text().splitlines() if line.startswith("python3 -m venv")]
    assert lines[0].endswith("twin run scenarios/default.toml")
    assert lines[1].endswith("python -m pytest -q")
