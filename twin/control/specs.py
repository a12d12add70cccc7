"""Controllers named the way a person writes them: the ``--controllers`` grammar of ``twin compare`` and what the
Python API takes for a list of controllers (:func:`controller_entries`).

A spec is ``TYPE``, ``TYPE:VALUE`` or ``TYPE:key=value+key=value`` (:func:`parse_controller`): ``VALUE`` is the
:data:`SHORTHAND` key of its type (the voltage of ``fixed:7V``, the mapping of ``hybrid:1``), ``key=value`` pairs
set any key of the ``[controller]`` table (a dotted key one inside a table of it), ``+label=NAME`` names the variant
(:func:`labelled`), ``python:CLASS+key=value`` a plugin with its params. :func:`split_specs` splits a comma list
where a spec can start, so values and paths may hold commas (docs/controllers.md).

Errors are :class:`~twin.util.errors.ScenarioError`, one line naming the spec.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

from ..util.errors import ScenarioError
from .base import Controller
from .rig_controller import RigController

SHORTHAND = {
    "fixed": "voltage",
    "skyhook": "mode",
    "groundhook": "mode",
    "modal_skyhook": "mode",
    "hybrid": "mapping",
    "hinf": "mapping",
    "external": "address",
    "decentralized": "law.type",
}
SPEC_START = re.compile(r"\s*[A-Za-z_][\w-]*\s*(?::|$)")  # where a spec can start: TYPE, then ":" or the end
SETTING = re.compile(r"\+(?=\s*[A-Za-z_][\w.]*\s*=)")  # a "+" that starts a key=value (or table.key=value) setting
PLUGIN_CLASS = re.compile(r".*?:[A-Za-z_]\w*(?=\+|$)|[^+:]*(?=\+|$)")  # a python: spec's class: up to the first ":Name" before "+" or the end
Controllers = Sequence[Any] | Mapping[str, Any]
"""What :func:`run` compares: specs (``"fixed:7V"``), controller tables (``{"type": "fixed", "voltage": "7 V"}``, a
``label`` key names it), controller instances or zero-argument factories of one; or a mapping of labels to any of them."""


def split_specs(text: str) -> list[str]:
    """``"closed,fixed:7V"`` -> ``["closed", "fixed:7V"]``: a comma starts a spec only where one can start (module docstring)."""
    specs: list[str] = []
    for piece in text.split(","):
        if specs and not (SPEC_START.match(piece) or not piece.strip()):
            specs[-1] += "," + piece
        else:
            specs.append(piece)
    return [spec.strip() for spec in specs if spec.strip()]


def parse_controller(spec: str) -> dict:
    """``"fixed:7V"`` -> ``{"type": "fixed", "voltage": "7V"}`` (see the module docstring)."""
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    if kind == "python":
        return _python_controller(spec, rest)
    if not kind:
        raise ScenarioError(f"--controllers {spec!r}: expected TYPE, TYPE:VALUE or TYPE:key=value+key=value")
    if SETTING.search(kind):  # TYPE+key=value, no ":" (closed+label=shut)
        kind, _, settings = kind.partition("+")
        rest = "+" + settings + (":" + rest if rest else "")
    table: dict = {"type": kind}
    if not rest:
        return table
    for part in SETTING.split(rest):
        if not part:
            continue  # before a leading "+"
        key, eq, value = part.partition("=")
        if not eq:
            if kind not in SHORTHAND:
                raise ScenarioError(f"--controllers {spec!r}: {kind} takes key=value settings, not a bare value")
            key, value = SHORTHAND[kind], part
        value = value.strip()
        *tables, name = key.strip().split(".")  # law.c_sky=2000: a key of a table inside the controller's
        into = table
        for part in tables:
            into = into.setdefault(part, {})
            if not isinstance(into, dict):
                raise ScenarioError(f"--controllers {spec!r}: {part!r} is a value, not a table")
        try:
            into[name] = int(value) if name == "mapping" else float(value)
        except ValueError:
            into[name] = value
    return table


def _python_controller(spec: str, rest: str) -> dict:
    """``python:CLASS+key=value+...`` -> a ``type = "python"`` table: ``rate`` sets ``controller.rate``, other keys its ``params``."""
    found = PLUGIN_CLASS.match(rest)
    where = found.group(0) if found else ""
    if not where.strip():
        raise ScenarioError(f"--controllers {spec!r}: expected python:file.py:Class, python:module:Class or python:entry-point-name")
    first, *settings = SETTING.split(rest[len(where) :])
    if first:
        raise ScenarioError(f"--controllers {spec!r}: expected +key=value after the class, got {first!r}")
    table: dict = {"type": "python", "class": where.strip()}
    params: dict = {}
    for part in settings:
        key, _, value = part.partition("=")
        value = value.strip()
        try:
            number: float | str = float(value)
        except ValueError:
            number = value
        if key.strip() == "rate":
            table["rate"] = number
        else:
            params[key.strip()] = number
    if params:
        table["params"] = params
    return table


def labelled(table: dict, spec: str) -> tuple[dict, str]:
    """``table`` without its ``label`` setting (``+label=NAME``: a plugin's goes into its params), and the variant's
    label: that name, or the spec as given."""
    table = dict(table)
    label = table.pop("label", None)
    params = table.get("params")
    if isinstance(params, dict) and "label" in params:
        params = dict(params)
        label = params.pop("label")
        table["params"] = params
        if not params:
            table.pop("params")
    if label is None:
        return table, spec
    text = str(label).strip()
    if not text or "," in text:
        raise ScenarioError(f"--controllers {spec!r}: +label= expects a name without commas, got {label!r}")
    return table, text


def controller_entries(controllers: Controllers) -> list[tuple[str, dict | None, Any]]:
    """``(label, controller table or None, controller object or None)`` of each item of ``controllers``."""
    items = list(controllers.items()) if isinstance(controllers, Mapping) else [(None, c) for c in controllers]
    out: list[tuple[str, dict | None, Any]] = []
    for given, item in items:
        if isinstance(item, str):
            table, label = labelled(parse_controller(item), item)
            out.append((given or label, table, None))
        elif isinstance(item, Mapping):
            table, label = labelled(dict(item), str(item.get("type", "")))
            out.append((given or label, table, None))
        elif isinstance(item, (Controller, RigController)):
            out.append((given or str(getattr(item, "name", "") or type(item).__name__), None, item))
        elif callable(item) and not isinstance(item, type):
            out.append((str(given or getattr(item, "__name__", "controller")), None, item))
        else:
            raise ScenarioError(
                f"controllers: expected a spec ('fixed:7V'), a controller table, a Controller instance or a zero-argument factory of one, "
                f"got {item!r}"
                + (" (the class itself: give an instance, or the class as a factory with lambda: Class(rate))" if isinstance(item, type) else "")
            )
    return out


__all__ = ["SHORTHAND", "Controllers", "controller_entries", "labelled", "parse_controller", "split_specs"]
