"""One-line warnings about a passing verdict a CI log reader should not take at face value.

A run that PASSED (it completed and every expectation held, or it had none) is still flagged when

* it hit the bump stops (``bumpstop_hits`` > 0): its metrics include the stops' impacts;
* its isolation ratio is above 1: the carrier moved more than the base (the warning says what to compare it with:
  on the resonance every valve setting amplifies, the closed valve and the fully open one too);
* it came within :data:`NEAR` (5 %) of an interlock limit: the air spring's pressure rating
  (``spring_overpressure``), the valve's (``valve_overpressure``, spring or accumulator pressure),
  or the stroke that trips ``stroke_overrun`` (the bump stops plus :data:`twin.run.simulation.STROKE_OVERRUN_MARGIN`).

Any real-time run, passed or not, is flagged when it asked for real-time scheduling and was refused it
(:func:`realtime_warnings`).

The limits are the rig's own (the scenario's ``rig`` parameters), as the simulator's interlocks read them.

Beside an isolation ratio above 1, the console summary and ``summary.png``'s headline say what it means
(:func:`isolation_note`): where a sine's (or a sweep's) frequency sits against the rig's resonance, the natural frequencies of
the linearized rig with the valve fully open and closed (:func:`twin.rig.linear_plant.natural_frequency_hz`, about
10 ms after a run).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ...excitation import SineExcitation, SumOfSinesExcitation, SweptSineExcitation
from ...scenario import LoadedScenario
from ...util.units import PSI

NEAR = 0.05
"""How close to an interlock limit (fraction of the limit) a passing run is flagged."""


def near_interlocks(loaded: LoadedScenario, document: dict[str, Any]) -> list[str]:
    """What came within :data:`NEAR` of an interlock limit, one phrase each (empty when nothing did or a value is missing);
    an interlock that is off is not near: ``stroke_overrun`` with ``physics.free_stroke``."""
    from ...run.simulation import STROKE_OVERRUN_MARGIN

    rig = loaded.scenario.rig
    pa = rig.gas.ambient_pressure
    found = []
    ps, pr, xr = document.get("ps_max_pa"), document.get("pr_max_pa"), document.get("max_abs_xr_m")
    spring, valve = rig.spring.max_pressure_gauge, rig.valve.max_pressure_gauge
    if ps is not None and ps - pa >= (1 - NEAR) * spring:
        found.append(f"Ps {(ps - pa) / PSI:.1f} psig of the spring's {spring / PSI:.0f} psig rating (spring_overpressure)")
    if ps is not None and pr is not None and max(ps, pr) - pa >= (1 - NEAR) * valve:
        found.append(f"{(max(ps, pr) - pa) / PSI:.1f} psig at the valve of its {valve / PSI:.0f} psig rating (valve_overpressure)")
    overrun = rig.spring.stroke + STROKE_OVERRUN_MARGIN
    if xr is not None and xr >= (1 - NEAR) * overrun and not loaded.scenario.physics.free_stroke:  # free stroke: no overrun trips
        found.append(f"max |Xr| {xr * 1e3:.1f} mm of the {overrun * 1e3:.1f} mm that trips stroke_overrun")
    return found


def realtime_warnings(loaded: LoadedScenario, document: dict[str, Any]) -> list[str]:
    """A real-time run that asked for real-time scheduling and ran without it: its deadline misses measure the machine's
    scheduler as much as the controller (:mod:`twin.util.realtime_priority`)."""
    asked = getattr(loaded.scenario.controller, "realtime_priority", 0)
    if "deadline_misses" not in document or document.get("realtime_priority", 0) or not asked:
        return []
    return [
        f"{loaded.scenario.name}: ran in real time at normal scheduling priority (SCHED_FIFO {asked} not granted: it needs root, CAP_SYS_NICE "
        f"or an rtprio limit, ulimit -r): its {document['deadline_misses']} deadline misses include the time-sharing scheduler's delays"
    ]


NEAR_RESONANCE = 1.1
"""A frequency within this factor of the rig's resonance band (valve open to closed) sits on the resonance."""


def resonance_hz(loaded: LoadedScenario) -> tuple[float, float]:
    """The natural frequencies [Hz] of the rig of ``loaded`` linearized with the valve fully open and closed (0 V)."""
    from ...rig.linear_plant import natural_frequency_hz

    rig = loaded.scenario.rig
    return natural_frequency_hz(rig, rig.valve.full_voltage), natural_frequency_hz(rig, 0.0)


def _hz(values: list[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.3g} Hz" if format(lo, ".3g") == format(hi, ".3g") else f"{lo:.3g}-{hi:.3g} Hz"


def isolation_note(loaded: LoadedScenario, document: dict[str, Any]) -> str:
    """What an isolation ratio above 1 means, in parentheses (empty for a ratio up to 1, a network rig or no ratio):
    for a sine (a sum of sines, a sweep) where its frequency sits against the rig's resonance (:func:`resonance_hz`),
    e.g. ``(> 1: the 1.75-2.07 Hz sines sit on the rig's resonance, 1.41 Hz valve open to 1.71 Hz closed)``."""
    ratio = document.get("isolation_ratio")
    if not isinstance(ratio, float) or not ratio > 1 or loaded.is_network:
        return ""
    opened, closed = resonance_hz(loaded)
    known = [f for f in (opened, closed) if math.isfinite(f)]
    if not known:
        return "(> 1: the carrier moved more than the base)"
    lo, hi = min(known), max(known)
    band = f"{opened:.3g} Hz valve open to {closed:.3g} Hz closed" if len(known) == 2 else f"{known[0]:.3g} Hz"
    excitation = loaded.scenario.excitation
    frequencies: list[float] = []
    if isinstance(excitation, SineExcitation):
        frequencies = [excitation.frequency / (2 * math.pi)]
    elif isinstance(excitation, SumOfSinesExcitation):
        frequencies = [c.omega / (2 * math.pi) for c in excitation.components_si() if c.amplitude]
    elif isinstance(excitation, SweptSineExcitation):
        frequencies = [excitation.f_start, excitation.f_stop]
    if not frequencies:
        return f"(> 1: the carrier moved more than the base; the rig's resonance is {band})"
    below, above = max(frequencies) < lo / NEAR_RESONANCE, min(frequencies) > hi * NEAR_RESONANCE
    if isinstance(excitation, SweptSineExcitation):
        what = "sweep stays below" if below else "sweep stays above" if above else "sweep crosses"
    else:
        what = ("sine sits" if len(frequencies) == 1 else "sines sit") + (" below" if below else " above" if above else " on")
    return f"(> 1: the {_hz(frequencies)} {what} the rig's resonance, {band})"


PASSIVE = ("closed", "fixed:9V")
"""The passive settings a run whose carrier moved more than its base is to be judged against (the valve shut, fully open)."""


def compare_specs(loaded: LoadedScenario) -> str:
    """``twin compare --controllers`` for the :data:`PASSIVE` settings and the run's own controller with its settings
    (each beyond the defaults as ``+key=value``; a plugin file's path absolute, since compare starts a relative one at
    the current directory), quoted for a shell where it needs it: the command the warning suggests runs as printed."""
    import shlex

    from ...control.plugins import is_file_spec, split_spec

    ctrl = loaded.scenario.controller
    settings = _flat(ctrl.model_dump(mode="json", exclude_defaults=True, by_alias=True))
    settings.pop("type", None)
    if ctrl.type == "closed" and not settings:
        own = None
    elif ctrl.type == "fixed" and set(settings) == {"voltage"}:
        own = f"fixed:{ctrl.voltage:g}V"
    elif ctrl.type == "python":
        cls = settings.pop("class")
        parts = split_spec(cls)
        if parts is not None and is_file_spec(parts[0]) and not Path(parts[0]).is_absolute():
            cls = f"{(loaded.base_dir / parts[0]).resolve()}:{parts[1]}"
        own = f"python:{cls}" + "".join(f"+{key.removeprefix('params.')}={value}" for key, value in settings.items())
    else:
        own = ctrl.type + (":" + "+".join(f"{key}={value}" for key, value in settings.items()) if settings else "")
    specs = [*PASSIVE, *([own] if own and own not in PASSIVE else [])]
    return shlex.quote(",".join(specs))


def _flat(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"law": {"c_sky": 2000}}`` -> ``{"law.c_sky": 2000}`` (the dotted keys compare's ``+key=value`` takes)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def verdict_warnings(loaded: LoadedScenario, document: dict[str, Any]) -> list[str]:
    """One line per reason not to trust ``document``'s PASSED at face value (none for a run that did not pass)."""
    if not document["passed"]:
        return []
    name = loaded.scenario.name
    held = f"PASSED its {len(document['expectations'])} expectation(s)" if document["expectations"] else "PASSED (no expectations)"
    out = []
    hits = document.get("bumpstop_hits") or 0
    if hits:
        stroke_mm = loaded.scenario.rig.spring.stroke * 1e3
        out.append(
            f"{name}: {held} while hitting the bump stops {hits} time(s) (max |Xr| {document['max_abs_xr_m'] * 1e3:.1f} mm, "
            f"stops at ±{stroke_mm:.1f} mm): its metrics include the impacts"
        )
    ratio = document.get("isolation_ratio")
    if ratio is not None and ratio > 1:
        out.append(
            f"{name}: {held} with isolation ratio {ratio:.2f} > 1: the carrier moved more than the base (RMS Xs/Xd); near "
            "the rig's resonance every valve setting amplifies, so judge it against the passive ones: twin compare "
            f"{loaded.path or 'SCENARIO'} --controllers {compare_specs(loaded)}"
        )
    for what in near_interlocks(loaded, document):
        out.append(f"{name}: {held} within {NEAR:.0%} of an interlock: {what}")
    return out


__all__ = [
    "NEAR",
    "NEAR_RESONANCE",
    "PASSIVE",
    "compare_specs",
    "isolation_note",
    "near_interlocks",
    "realtime_warnings",
    "resonance_hz",
    "verdict_warnings",
]
