"""The quantities a scenario wrote in a unit of its own (``"2 gal"``, ``"1 kHz"``), to report beside the SI values
every reader gets: ``scenario.resolved.json``'s ``as_written`` and ``twin.Run.as_written``.

The scenario's table as read (the file, then its ``--set`` overrides: ``LoadedScenario.raw``) is walked for strings
that are a number followed by a unit; each is kept under its dotted key (an array's tables as ``key[1]``, 1-based,
as the error messages count them). Bare numbers are SI already and words (``type = "hybrid"``) are no quantities.
"""

from __future__ import annotations

import re
from typing import Any

QUANTITY = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*[^\W\d_]")
"""A number, then a unit starting with a letter (``2 gal``, ``0.25in``, ``-3 kPa``, ``20 °C`` is not: its unit is ``°C``)."""


def is_quantity(text: str) -> bool:
    """Whether ``text`` is a number followed by a unit (``"120 psi"``; not ``"7.3"``, not ``"hybrid"``)."""
    return bool(QUANTITY.match(text)) or bool(re.match(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*°", text))


def written_quantities(raw: dict[str, Any], prefix: str = "") -> dict[str, str]:
    """``{dotted key: text}`` of every quantity ``raw`` (a scenario table as parsed) wrote with a unit (module docstring)."""
    out: dict[str, str] = {}
    for key, value in raw.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(written_quantities(value, name + "."))
        elif isinstance(value, list):
            for i, item in enumerate(value, 1):
                if isinstance(item, dict):
                    out.update(written_quantities(item, f"{name}[{i}]."))
                elif isinstance(item, str) and is_quantity(item):
                    out[f"{name}[{i}]"] = item.strip()
        elif isinstance(value, str) and is_quantity(value):
            out[name] = value.strip()
    return out


__all__ = ["is_quantity", "written_quantities"]
