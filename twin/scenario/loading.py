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

from ..control import RIG_LAWS
from ..rig.description import DEFAULT_RIG, Described, load_description
from ..rig.description.catalogue import DescriptionError
from ..rig.description.channels import metric_names
from ..rig.description.single import ELEMENT_GROUPS, element_keys_as_groups, is_single_circuit, parameter_groups, shared_groups
from ..rig.description.trim import trim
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
    context: dict[str, Any] = {}
    if isinstance(rig, dict):  # the rig on its description and parameter set (anything else is refused by the model, naming the key)
        described = _described(rig, source, overrides, base_dir)
        table = {key: value for key, value in rig.items() if key != "description"}
        if is_single_circuit(described):
            try:
                table = element_keys_as_groups(described, table)
            except KeyedError as err:
                raise ScenarioError(line(source, f"rig.{err.key}", err.message, blame(overrides, ["rig", *err.key.split(".")], ()))) from None
            raw = {**raw, "rig": on_parameter_set(table, calibration_choice(calibration), parameter_groups(described))}
        else:
            described = _network_rig(rig, table, source, overrides, base_dir)
            raw = {**raw, "rig": on_parameter_set({}, calibration_choice(calibration), shared_groups(described))}
            context["metric_names"] = metric_names(described)
    try:
        scenario = Scenario.model_validate(raw, context=context)
    except ValidationError as err:
        complaint = explain(Scenario, raw, err.errors(include_url=False)[0])
        related = complaint.related + _element_names(described, complaint.keys)
        raise ScenarioError(line(source, complaint.key, complaint.message, blame(overrides, complaint.keys, related))) from None
    if context:
        _runs_on_a_network(scenario, source, overrides, tuple(described.description.posts) if described is not None else ())
    else:
        _runs_on_the_single_circuit(scenario, source, overrides)
    return scenario, described


def _network_rig(rig: dict[str, Any], table: dict[str, Any], source: str, overrides: list[str], base_dir: Path | None) -> Described:
    """A network rig's description with the scenario's ``[rig]`` keys over its own (a problem in one of those names the scenario's key)."""
    try:
        described = load_description(str(rig.get("description", DEFAULT_RIG)), base_dir, changes=table)
        try:
            trim(described)  # a load it cannot carry is refused now, not when it runs
        except KeyedError as err:
            raise DescriptionError(str(described.path), err.key, err.message) from None
        return described
    except DescriptionError as err:
        if err.key.split(".")[0] not in table:
            raise
        keys = ["rig", *err.key.split(".")]
        raise ScenarioError(line(source, ".".join(keys), err.message, blame(overrides, keys, ()))) from None


def _runs_on_the_single_circuit(scenario: Scenario, source: str, overrides: list[str]) -> None:
    """What the single-spring rig refuses: the keys only a network rig has a meaning for (one line naming the first)."""
    c = scenario.controller
    refused = [
        (
            c.type == "external" and bool(getattr(c, "inputs", None) or getattr(c, "commands", None)),
            "controller.inputs" if getattr(c, "inputs", None) else "controller.commands",
            "names channels of a network rig (wire format 2); the single-spring rig's external controller gets xs, xd, ps (wire format 1)",
        ),
        (
            c.type in RIG_LAWS,
            "controller.type",
            f"{c.type!r} controls the many valves of a network rig (rig.description); on the single-spring rig name the law itself "
            "(type = 'skyhook', 'hybrid', ...)",
        ),
        (
            bool(scenario.excitations),
            "excitations",
            "an excitation per post needs a network rig with several posts (rig.description); the single-spring rig plays [excitation]",
        ),
        (
            bool(scenario.events),
            "events",
            "a load change during the run needs a network rig in this release (rig.description), not the single circuit",
        ),
    ]
    for applies, key, message in refused:
        if applies:
            raise ScenarioError(line(source, key, message, blame(overrides, key.split(".")[:1] if key.startswith("controller") else [key], ())))


def _runs_on_a_network(scenario: Scenario, source: str, overrides: list[str], posts: tuple[str, ...]) -> None:
    """What a network rig's run takes: the physical model, a controller in the twin's process (not an external one
    yet), and ``[excitations.<post>]`` only of the rig's ``posts``."""
    for name in scenario.excitations:
        if name not in posts:
            raise ScenarioError(
                line(
                    source,
                    f"excitations.{name}",
                    f"the rig has no post {name!r} (its posts: {', '.join(posts)})",
                    blame(overrides, ["excitations", name], ()),
                )
            )
    if scenario.physics.model != "physical":
        raise ScenarioError(
            line(
                source,
                "physics.model",
                "expected 'physical' on a network rig (the thesis model is the single circuit's)",
                blame(overrides, ["physics", "model"], ()),
            )
        )
    if scenario.controller.type == "external" and scenario.controller.realtime:
        raise ScenarioError(
            line(
                source,
                "controller.realtime",
                "an external controller of a network rig runs lock-step in this release (real time: the single-spring rig's)",
                blame(overrides, ["controller", "realtime"], ()),
            )
        )


def _element_names(described: Described | None, keys: list[str]) -> tuple[str, ...]:
    """``rig.<group>.<key>`` of a single-circuit rig's element also as ``rig.<elements>.<its name>.<key>`` (how a ``--set`` may have named it)."""
    if described is None or len(keys) < 2 or keys[0] != "rig":
        return ()
    plural = next((p for p, group in ELEMENT_GROUPS.items() if group == keys[1]), None)
    if plural is None:
        return ()
    return (".".join(["rig", plural, next(iter(getattr(described.description, plural))), *keys[2:]]),)


def _described(rig: dict[str, Any], source: str, overrides: list[str], base_dir: Path | None) -> Described:
    """The scenario's rig description (``rig.description``, default the thesis rig), checked."""
    ref = rig.get("description", DEFAULT_RIG)
    where = blame(overrides, ["rig", "description"], ())
    if not isinstance(ref, str) or not ref.strip():
        raise ScenarioError(line(source, "rig.description", f"expected a shipped rig's name or a description file's path, got {ref!r}", where))
    try:
        return load_description(ref, base_dir)
    except KeyedError as err:
        raise ScenarioError(line(source, f"rig.{err.key}", err.message, where)) from None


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
    if isinstance(raw.get("rig"), str):  # rig = "name": the description alone, a table --set can add keys to
        raw = {**raw, "rig": {"description": raw["rig"]}}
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
