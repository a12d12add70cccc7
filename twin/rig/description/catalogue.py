"""Finding and reading rig descriptions: a shipped one by name (``"wang2012"``), a user's by path (``"my_rig.toml"``).

The shipped descriptions are package data (``twin/assets/rigs/<name>.toml``), so an installed twin finds them by
name. Every problem is one line naming the file and the key (:class:`~twin.util.errors.ScenarioError`).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ...util.errors import ScenarioError, explain, line, shown_path
from ...util.schema import KeyedError
from ...util.toml_files import read_toml
from .datasheet import SpringTable, read_table
from .network import Network, network
from .schema import TABLE_GIVES, RigDescription

RIGS = Path(str(resources.files("twin") / "assets" / "rigs"))
"""The shipped descriptions' folder."""
DEFAULT_RIG = "wang2012"
"""The thesis rig: what a scenario that names no rig runs."""


def shipped_rigs() -> list[str]:
    """The names of the shipped descriptions."""
    return sorted(p.stem for p in RIGS.glob("*.toml"))


def rig_path(ref: str, base_dir: Path | None = None) -> Path:
    """The file of description ``ref``: a shipped name (no folder, no ``.toml``), else a path from ``base_dir`` (default:
    the working folder). KeyedError (key ``description``) if there is no such rig or file."""
    if "/" not in ref and "\\" not in ref and not ref.endswith(".toml"):
        path = RIGS / f"{ref}.toml"
        if not path.is_file():
            raise KeyedError(
                "description", f"expected a shipped rig ({', '.join(shipped_rigs())}) or a description file ending in .toml, got {ref!r}"
            )
        return path
    path = Path(ref).expanduser()
    path = path if path.is_absolute() else (base_dir or Path.cwd()) / path
    if not path.is_file():
        raise KeyedError(
            "description", f"expected a rig description file (TOML), {shown_path(path)} {'is a folder' if path.is_dir() else 'does not exist'}"
        )
    return path


@dataclass(frozen=True)
class Described:
    """A checked description: where it came from, its validated tables, its network, the raw table it was read as, and
    its datasheet springs' tables by spring (:mod:`.datasheet`; their parametric keys set from them at nominal height)."""

    ref: str
    path: Path
    description: RigDescription
    network: Network
    raw: dict[str, Any]
    tables: dict[str, SpringTable] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The description's name: its file's stem."""
        return self.path.stem

    @property
    def is_shipped(self) -> bool:
        return self.path.parent == RIGS


def load_description(ref: str, base_dir: Path | None = None, changes: dict[str, Any] | None = None) -> Described:
    """Read, change (``changes``: a table of keys over the file's, as a scenario's ``[rig]`` element keys give) and check description ``ref``."""
    path = rig_path(ref, base_dir)
    raw = _read(str(path.resolve()))
    if changes:
        raw = _merged(raw, changes)
    description, net = _checked(raw, str(path))
    return Described(ref, path, description, net, raw, _datasheets(description, path))


@lru_cache(maxsize=16)
def _read_cached(path: str, mtime_ns: int) -> dict[str, Any]:
    return read_toml(Path(path), "rig description")[1]


def _read(path: str) -> dict[str, Any]:
    return copy.deepcopy(_read_cached(path, Path(path).stat().st_mtime_ns))


def _merged(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in changes.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


class DescriptionError(ScenarioError):
    """A description that is not a rig: one line ``<file>: <key>: <message>``, with the ``key`` and ``message`` apart
    (a scenario that changed the key names itself instead)."""

    def __init__(self, source: str, key: str, message: str) -> None:
        super().__init__(line(source, key, message, None))
        self.key, self.message = key, message


def _datasheets(description: RigDescription, path: Path) -> dict[str, SpringTable]:
    """Each table spring's :class:`SpringTable` (its file relative to the description's), its parametric keys set from it."""
    out: dict[str, SpringTable] = {}
    for name, spring in description.springs.items():
        if not spring.table:
            continue
        given = sorted(set(TABLE_GIVES) & spring.model_fields_set)
        if given:
            raise DescriptionError(str(path), f"springs.{name}.{given[0]}", "the spring's table gives it; remove it or the table")
        file = Path(spring.table).expanduser()
        file = file if file.is_absolute() else path.parent / file
        try:
            table = read_table(file, spring.nominal_height, spring.stroke, "table")
        except KeyedError as err:
            raise DescriptionError(str(path), f"springs.{name}.{err.key}", err.message) from None
        area, slope, volume, dvdx = table.at(0.0)
        spring.aeff0, spring.aeff_slope, spring.volume0, spring.dvdx = area, slope, volume, dvdx
        out[name] = table
    return out


def _checked(raw: dict[str, Any], source: str) -> tuple[RigDescription, Network]:
    try:
        description = RigDescription.model_validate(raw)
    except ValidationError as err:
        complaint = explain(RigDescription, raw, err.errors(include_url=False)[0])
        raise DescriptionError(source, complaint.key, complaint.message) from None
    try:
        return description, network(description)
    except KeyedError as err:
        raise DescriptionError(source, err.key, err.message) from None
