"""Reading TOML files (scenarios, sweeps) with one-line errors."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from .errors import ScenarioError, line


def read_toml(path: Path, kind: str, error: type[ScenarioError] = ScenarioError) -> tuple[str, dict[str, Any]]:
    """The text and parsed table of a TOML ``kind`` file ("scenario", "sweep"); one-line ``error`` if unreadable."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise error(f"{path}: expected an existing {kind} file (TOML), not found") from None
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
        raise error(f"{path}: expected a readable {kind} file (TOML), {reason}") from None
    return text, parse_toml(text, str(path), error)


def parse_toml(text: str, source: str, error: type[ScenarioError] = ScenarioError) -> dict[str, Any]:
    """The table of TOML ``text``; a one-line ``error`` naming ``source`` and the line if it is not valid TOML."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        where = re.search(r"\(at (line \d+, column \d+)\)", str(err))
        what = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
        raise error(line(source, where.group(1) if where else "(file)", f"expected valid TOML ({what})", None)) from None
