"""Reading TOML files (scenarios, sweeps, rig descriptions) with one-line errors.

A UTF-8 byte-order mark at the start is accepted (editors on Windows write one). Every problem is one line naming
the file: invalid TOML (with its line and column), an integer longer than Python reads (4300 digits), and values nested
deeper than :data:`MAX_DEPTH` arrays and tables (no scenario needs more than a few; deeper ones would exhaust the
recursion of the parser or of the validation).
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path
from typing import Any

from .errors import ScenarioError, line, shown_path

NEWLINE = "\n"
MAX_DEPTH = 32
"""Deepest nesting of arrays and tables in a scenario or sweep file, or a ``--set`` value."""


def read_toml(path: Path, kind: str, error: type[ScenarioError] = ScenarioError) -> tuple[str, dict[str, Any]]:
    """The text (without a byte-order mark) and parsed table of a TOML ``kind`` file ("scenario", "sweep"); one-line ``error`` if unreadable."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise error(f"{shown_path(path)}: expected an existing {kind} file (TOML), not found") from None
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
        raise error(f"{shown_path(path)}: expected a readable {kind} file (TOML), {reason}") from None
    return text, parse_toml(text, str(path), error)


def parse_toml(text: str, source: str, error: type[ScenarioError] = ScenarioError) -> dict[str, Any]:
    """The table of TOML ``text``; a one-line ``error`` naming ``source`` and the line if it is not valid TOML."""
    text = text.removeprefix("\ufeff")
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        where = re.search(r"\(at (line \d+, column \d+)\)", str(err))
        what = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
        raise error(line(source, where.group(1) if where else "(file)", f"expected valid TOML ({what})", None)) from None
    except RecursionError:
        raise error(
            line(source, "(file)", f"expected values nested at most {MAX_DEPTH} deep (arrays, tables); these are nested too deep to read", None)
        ) from None
    except ValueError:  # an integer beyond Python's int-string limit
        limit = sys.get_int_max_str_digits()
        long = re.search(rf"\d[\d_]{{{limit},}}", text)
        at = f"line {text.count(NEWLINE, 0, long.start()) + 1}" if long else "(file)"
        raise error(line(source, at, f"expected a number of at most {limit} digits", None)) from None
    nested = too_deep(table)
    if nested is not None:
        raise error(line(source, nested, f"expected values nested at most {MAX_DEPTH} deep (arrays, tables)", None))
    return table


def too_deep(value: Any, limit: int = MAX_DEPTH) -> str | None:
    """The dotted key (arrays 1-based) of the first value nested deeper than ``limit`` arrays and tables in ``value``, or None."""
    stack: list[tuple[Any, str, int]] = [(value, "", 0)]
    while stack:  # not recursive: the point is to refuse what recursion cannot handle
        node, key, depth = stack.pop()
        if depth > limit:
            return key or "(top level)"
        if isinstance(node, dict):
            stack.extend((child, f"{key}.{name}" if key else str(name), depth + 1) for name, child in node.items())
        elif isinstance(node, list):
            stack.extend((child, f"{key}[{i + 1}]", depth + 1) for i, child in enumerate(node))
    return None
