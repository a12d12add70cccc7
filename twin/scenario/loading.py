"""Loading a scenario from a file, a TOML text or a table: overrides, validation, the calibration choice.

``calibration`` chooses the rig's parameter set: True starts every rig value from
twin/data/calibrated.toml, False from the built-in defaults, a path from that parameter
file (``twin fit`` writes them), None reads the choice at the call (``TWIN_CALIBRATION``,
else the file's ``enabled`` flag).
A scenario's ``[rig]`` table and ``--set`` items win over either.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..rig.description import DEFAULT_RIG, Described, load_description
from ..rig.description.single import ELEMENT_GROUPS, element_keys_as_groups, is_single_circuit, parameter_groups
from ..rig.params import Calibration, calibration_choice, on_parameter_set
from ..util.errors import ScenarioError, explain, line, shown_path
from ..util.schema import KeyedError
from ..util.toml_files import MAX_DEPTH, parse_toml, read_toml, too_deep
from .bare_numbers import bare_number_warnings
from .command import check_inputs
from .model import LoadedScenario, Scenario
from .overrides import apply_overrides, blame


def validate(
    raw: dict[str, Any], source: str, overrides: list[str] | None = None, *, calibration: Calibration = None, base_dir: Path | None = None
) -> Scenario:
    """Validate a raw scenario table; raise :class:`ScenarioError` on the first problem.

    ``overrides``: the ``--set`` items already applied to ``raw``, so a message
    can name the one that caused it. ``calibration``: the rig's parameter set
    (True calibrated, False built-in, a parameter file, None as the environment and the calibration file say now).
    ``base_dir``: where a rig description's relative path starts (default the working folder).
    """
    return _validated(raw, source, overrides or [], calibration, base_dir)[0]


def _validated(
    raw: dict[str, Any], source: str, overrides: list[str], calibration: Calibration, base_dir: Path | None
) -> tuple[Scenario, Described | None]:
    rig = raw.get("rig", {})
    described = None
    if isinstance(rig, str):  # rig = "name": the description alone
        rig = {"description": rig}
    if isinstance(rig, dict):  # the rig on its description and parameter set (anything else is refused by the model, naming the key)
        described = _described(rig, source, overrides, base_dir)
        try:
            table = element_keys_as_groups(described, {key: value for key, value in rig.items() if key != "description"})
        except KeyedError as err:
            raise ScenarioError(line(source, f"rig.{err.key}", err.message, blame(overrides, ["rig", *err.key.split(".")], ()))) from None
        raw = {**raw, "rig": on_parameter_set(table, calibration_choice(calibration), parameter_groups(described))}
    try:
        return Scenario.model_validate(raw), described
    except ValidationError as err:
        complaint = explain(Scenario, raw, err.errors(include_url=False)[0])
        related = complaint.related + _element_names(described, complaint.keys)
        raise ScenarioError(line(source, complaint.key, complaint.message, blame(overrides, complaint.keys, related))) from None


def _element_names(described: Described | None, keys: list[str]) -> tuple[str, ...]:
    """``rig.<group>.<key>`` of a single-circuit rig's element also as ``rig.<elements>.<its name>.<key>`` (how a ``--set`` may have named it)."""
    if described is None or len(keys) < 2 or keys[0] != "rig":
        return ()
    plural = next((p for p, group in ELEMENT_GROUPS.items() if group == keys[1]), None)
    if plural is None:
        return ()
    return (".".join(["rig", plural, next(iter(getattr(described.description, plural))), *keys[2:]]),)


def _described(rig: dict[str, Any], source: str, overrides: list[str], base_dir: Path | None) -> Described:
    """The scenario's rig description (``rig.description``, default the thesis rig), checked; it must be a single-circuit rig to run."""
    ref = rig.get("description", DEFAULT_RIG)
    where = blame(overrides, ["rig", "description"], ())
    if not isinstance(ref, str) or not ref.strip():
        raise ScenarioError(line(source, "rig.description", f"expected a shipped rig's name or a description file's path, got {ref!r}", where))
    try:
        described = load_description(ref, base_dir)
    except KeyedError as err:
        raise ScenarioError(line(source, f"rig.{err.key}", err.message, where)) from None
    if not is_single_circuit(described):
        d = described.description
        raise ScenarioError(
            line(
                source,
                "rig.description",
                f"rig {described.name!r} ({len(d.springs)} spring(s), {len(d.posts)} post(s), {d.carrier.dof}) is a network this twin "
                "checks and draws (twin rig show) but cannot step yet: it runs one post, one spring, one pipe with its valve and one volume",
                where,
            )
        )
    return described


def load(path: str | Path, overrides: list[str] | None = None, *, calibration: Calibration = None) -> LoadedScenario:
    """Read, override and validate a scenario file (its name defaults to the file's stem; relative paths start at its folder)."""
    path = Path(path)
    text, raw = read_toml(path, "scenario")
    return _loaded(raw, text, overrides, calibration, path=path, name=path.stem)


def load_text(
    text: str,
    overrides: list[str] | None = None,
    *,
    calibration: Calibration = None,
    source: str = "<scenario>",
    folder: str | Path | None = None,
    name: str | None = None,
) -> LoadedScenario:
    """Override and validate a scenario given as TOML text.

    ``source`` names it in error messages; ``folder``: where relative paths (a ride file) start (default the working
    folder); ``name``: its name where the text sets none (as a file's stem names it).
    """
    return _loaded(parse_toml(text, source), text, overrides, calibration, source=source, folder=folder, name=name)


def load_dict(
    raw: dict[str, Any],
    overrides: list[str] | None = None,
    *,
    calibration: Calibration = None,
    source: str = "<scenario>",
    folder: str | Path | None = None,
) -> LoadedScenario:
    """Override and validate a scenario given as a table (as TOML would parse it; ``raw`` is not changed).

    Its ``text`` (what a run folder's ``scenario.toml`` holds) is the table written as TOML, before the
    overrides; ``source`` and ``folder`` as for :func:`load_text`.
    """
    return _loaded(raw, _as_toml(raw), overrides, calibration, source=source, folder=folder)


def _as_toml(raw: dict[str, Any]) -> str:
    """``raw`` as TOML text, headed by a comment saying it was given as a table; a note alone if TOML cannot hold it (e.g. None)."""
    import tomli_w

    header = "# given as a table (not a file) and written out as TOML by twin\n"
    try:
        return header + tomli_w.dumps(raw)
    except (TypeError, ValueError) as err:
        return header + f"# (it holds a value TOML cannot write: {err}; scenario.resolved.json holds the resolved scenario)\n"


def _loaded(
    raw: dict[str, Any],
    text: str,
    overrides: list[str] | None,
    calibration: Calibration,
    *,
    path: Path | None = None,
    name: str | None = None,
    source: str = "<scenario>",
    folder: str | Path | None = None,
) -> LoadedScenario:
    source = str(path) if path is not None else source
    if "base" in raw and "parameter" in raw and "excitation" not in raw:
        raise ScenarioError(
            f"{shown_path(source)}: a sweep file (it has 'base' and [[parameter]]), not a scenario: run it with twin sweep {path or '<file>'}"
        )
    deep = too_deep(raw)
    if deep is not None:  # a table given from Python (a file's is checked as it is read)
        raise ScenarioError(line(source, deep, f"expected values nested at most {MAX_DEPTH} deep (arrays, tables)", None))
    overrides = list(overrides or [])
    raw = apply_overrides(raw, overrides)
    if name is not None:
        raw.setdefault("name", name)
    choice = calibration_choice(calibration)
    base_dir = path.parent if path is not None else (Path(folder) if folder is not None else None)
    scenario, described = _validated(raw, source, overrides, choice, base_dir)
    loaded = LoadedScenario(
        scenario=scenario,
        rig_description=described,
        path=path,
        raw=raw,
        text=text,
        overrides=overrides,
        calibration=choice,
        folder=Path(folder) if folder is not None else None,
        origin=source,
        warnings=bare_number_warnings(raw, source, overrides, choice),
    )
    check_inputs(loaded)
    return loaded
