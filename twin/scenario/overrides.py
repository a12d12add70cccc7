"""``--set key=value`` items: parsing, applying them to a raw scenario table, and naming the one behind a problem."""

from __future__ import annotations

import copy
import sys
import tomllib
from typing import Any

from ..util.errors import ScenarioError, brief, show
from ..util.toml_files import MAX_DEPTH, too_deep


def parse_override(item: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"``; the value is read as TOML (number, string, bool, table) or a bare string."""
    if "=" not in item:
        raise ScenarioError(f"--set {brief(item)}: expected key=value (e.g. rig.accumulator.volume='10 gal')")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key or any(not part.strip() for part in key.split(".")):
        raise ScenarioError(f"--set {brief(item)}: expected a dotted key before '=' such as rig.carrier.mass")
    if not text.strip():
        raise ScenarioError(f"--set {brief(item)}: expected a value after '=' (a number, or a quantity such as '10 gal')")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    except RecursionError:
        raise ScenarioError(f"--set {brief(item)}: expected a value nested at most {MAX_DEPTH} deep (arrays, tables)") from None
    except ValueError:  # an integer beyond Python's int-string limit
        raise ScenarioError(f"--set {brief(item)}: expected a number of at most {sys.get_int_max_str_digits()} digits") from None
    if too_deep(value) is not None:
        raise ScenarioError(f"--set {brief(item)}: expected a value nested at most {MAX_DEPTH} deep (arrays, tables)")
    return [part.strip() for part in key.split(".")], value


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Set each ``key=value`` of ``overrides`` into a copy of the raw scenario table."""
    out = copy.deepcopy(raw)
    for item in overrides:
        keys, value = parse_override(item)
        node = out
        for i, part in enumerate(keys[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(keys[: i + 1])
                raise ScenarioError(f"--set {brief(item)}: {where}: expected a table to set {keys[i + 1]!r} in, but {where} is {show(child)}")
            node = child
        node[keys[-1]] = value
    return out


def blame(overrides: list[str], parts: list[str], related: tuple[str, ...]) -> str | None:
    """The last ``--set`` item that set ``parts`` (or a table above it, or a related key)."""
    targets = [parts] + [r.split(".") for r in related]
    for item in reversed(overrides):
        try:
            keys, _ = parse_override(item)
        except ScenarioError:
            continue
        for target in targets:
            n = min(len(keys), len(target))
            if keys[:n] == target[:n]:
                return item
    return None
