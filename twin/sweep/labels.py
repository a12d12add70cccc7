"""Axis labels in words and units for sweep plots and tables: ``accumulator volume [gal]``, not ``rig.accumulator.volume``.

A swept key's label is its words and a display unit: the unit the sweep file wrote its values in when it
wrote one (``"0.5 in"`` shows inches), else the unit of :data:`PARAMETERS` for the common keys, else a
readable fallback from the key's name and, for a rig parameter, its SI unit in :mod:`twin.rig.params`
(``json_schema_extra``) shown in the unit of :data:`DISPLAY` (lengths in mm, pressures in kPa, volumes in gal,
as the twin's other plots show them). A metric's label (:func:`metric_label`) comes from :data:`METRICS`,
in mm, kPa, V, s and m/s² like the run plots.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from ..util.units import GALLON


@dataclass(frozen=True)
class Label:
    """Words, the display unit (``""``: a number without one) and the factor from the SI value to that unit."""

    words: str
    unit: str = ""
    per_si: float = 1.0

    @property
    def text(self) -> str:
        """``accumulator volume [gal]``; the words alone without a unit."""
        return f"{self.words} [{self.unit}]" if self.unit else self.words


PARAMETERS: dict[str, Label] = {
    "rig.accumulator.volume": Label("accumulator volume", "gal", 1 / GALLON),
    "rig.carrier.mass": Label("carrier mass", "kg"),
    "rig.carrier.guide_friction": Label("guide friction", "N"),
    "rig.pipe.diameter": Label("pipe bore", "mm", 1e3),
    "rig.pipe.length": Label("pipe length", "m"),
    "rig.valve.bandwidth": Label("valve bandwidth", "Hz"),
    "rig.valve.orifice_diameter": Label("valve orifice diameter", "mm", 1e3),
    "rig.valve.discharge_coefficient": Label("valve discharge coefficient"),
    "rig.valve.max_pressure_gauge": Label("valve pressure limit", "kPa gauge", 1e-3),
    "rig.spring.max_pressure_gauge": Label("spring pressure limit", "kPa gauge", 1e-3),
    "rig.spring.stroke": Label("stroke to the bump stops", "mm", 1e3),
    "rig.spring.volume0": Label("air-spring volume", "gal", 1 / GALLON),
    "rig.operating.spring_pressure": Label("initial spring pressure", "kPa abs", 1e-3),
    "rig.operating.accumulator_pressure": Label("initial accumulator pressure", "kPa abs", 1e-3),
    "rig.shaker.bandwidth": Label("shaker bandwidth", "Hz"),
    "rig.thermal.time_constant": Label("thermal time constant", "s"),
    "controller": Label("controller"),
    "controller.voltage": Label("valve voltage", "V"),
    "controller.v_on": Label("on voltage", "V"),
    "controller.v_off": Label("off voltage", "V"),
    "controller.m": Label("sliding-surface slope m", "1/s"),
    "controller.rho": Label("switching gain ρ", "N"),
    "controller.phi": Label("boundary layer φ", "m/s"),
    "controller.c_sky": Label("skyhook damping", "N·s/m"),
    "controller.c_gnd": Label("groundhook damping", "N·s/m"),
    "controller.rate": Label("controller rate", "Hz"),
    "excitation.scale": Label("excitation scale", "× input"),
    "excitation.amplitude": Label("excitation amplitude", "mm", 1e3),
    "excitation.frequency": Label("excitation frequency", "rad/s"),
    "duration": Label("duration", "s"),
    "seed": Label("random seed"),
}
"""The labels of the keys sweeps vary most."""

DISPLAY: dict[str, tuple[str, float]] = {
    "m": ("mm", 1e3),
    "m^2": ("cm²", 1e4),
    "m^3": ("gal", 1 / GALLON),
    "Pa": ("kPa", 1e-3),
    "N*s/m": ("N·s/m", 1.0),
    "1": ("", 1.0),
}
"""Display unit and factor from SI for a rig parameter's SI unit (any other unit is shown as it is)."""

METRICS: dict[str, Label] = {
    "rms_xd_m": Label("RMS Xd (base)", "mm", 1e3),
    "rms_xs_m": Label("RMS Xs (carrier)", "mm", 1e3),
    "rms_xr_m": Label("RMS Xr (stroke)", "mm", 1e3),
    "isolation_ratio": Label("isolation ratio RMS Xs/Xd"),
    "rms_as_m_s2": Label("RMS carrier acceleration", "m/s²"),
    "rms_as_wk_m_s2": Label("Wk-weighted RMS acceleration", "m/s²"),
    "vdv_m_s1_75": Label("vibration dose value", "m/s^1.75"),
    "crest_factor": Label("crest factor"),
    "max_abs_xr_m": Label("peak stroke max |Xr|", "mm", 1e3),
    "rms_pitch_rad": Label("RMS pitch", "mrad", 1e3),
    "rms_pitch_rate_rad_s": Label("RMS pitch rate", "mrad/s", 1e3),
    "rms_roll_rad": Label("RMS roll", "mrad", 1e3),
    "rms_roll_rate_rad_s": Label("RMS roll rate", "mrad/s", 1e3),
    "bumpstop_hits": Label("bump-stop hits"),
    "stroke_needed_m": Label("stroke needed", "mm", 1e3),
    "ps_min_pa": Label("Ps min", "kPa abs", 1e-3),
    "ps_max_pa": Label("Ps max", "kPa abs", 1e-3),
    "ps_swing_pa": Label("Ps swing", "kPa", 1e-3),
    "pr_min_pa": Label("Pr min", "kPa abs", 1e-3),
    "pr_max_pa": Label("Pr max", "kPa abs", 1e-3),
    "valve_voltage_mean_v": Label("mean valve voltage", "V"),
    "valve_voltage_rms_v": Label("RMS valve voltage", "V"),
    "shaker_tracking_rms_m": Label("shaker tracking error RMS", "mm", 1e3),
    "sim_time_s": Label("simulated time", "s"),
    "wall_time_s": Label("wall time", "s"),
    "realtime_factor": Label("real-time factor"),
    "deadline_misses": Label("deadline misses"),
    "latency_p50_s": Label("latency p50", "ms", 1e3),
    "latency_p99_s": Label("latency p99", "ms", 1e3),
    "max_lateness_s": Label("max lateness", "ms", 1e3),
}
"""The labels of the metrics (:data:`twin.scenario.metric_names.METRIC_NAMES`, and a network rig's body's pitch and roll)."""

STROKE_METRICS = ("max_abs_xr_m", "stroke_needed_m")
"""Metrics measured against the stroke: their panels show the bump stops."""


@cache
def _rig_units() -> dict[str, str]:
    """``rig.<group>.<name>`` -> its SI unit, from the parameters' ``json_schema_extra``."""
    from ..rig.params import RigParams

    out = {}
    for group, field in RigParams.model_fields.items():
        model = field.annotation
        for name, f in getattr(model, "model_fields", {}).items():
            extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
            if extra.get("unit"):
                out[f"rig.{group}.{name}"] = str(extra["unit"])
    return out


def _words(key: str) -> str:
    """``rig.valve.crack_voltage`` -> ``valve crack voltage``; ``controller.params.c_sky`` -> ``controller c sky``."""
    parts = [p for p in key.split(".") if p not in ("rig", "params")]
    return " ".join(parts).replace("_", " ") or key


def _fallback(key: str) -> Label:
    si = _rig_units().get(key)
    if si is None:
        return Label(_words(key), "SI" if key not in ("controller",) else "")
    unit, factor = DISPLAY.get(si, (si, 1.0))
    words = _words(key)
    if unit == "kPa":
        gauge = key.endswith("_gauge")
        words = words.removesuffix(" gauge")
        unit = "kPa gauge" if gauge else "kPa abs"
    return Label(words, unit, factor)


def parameter_label(key: str, written: tuple[str, float] | None = None) -> Label:
    """The label of swept ``key``; ``written``: (unit, factor from SI) of the sweep file's values, which wins."""
    known = PARAMETERS.get(key) or _fallback(key)
    if written and written[0]:
        return Label(known.words, written[0], written[1])
    return known


SUFFIX_DISPLAY = (
    ("_m_s2", "m/s²", 1.0),
    ("_m_s1_75", "m/s^1.75", 1.0),
    ("_rad_s", "mrad/s", 1e3),
    ("_rad", "mrad", 1e3),
    ("_pa", "kPa abs", 1e-3),
    ("_kg", "g", 1e3),
    ("_nl", "normal L", 1.0),
    ("_s", "s", 1.0),
    ("_m", "mm", 1e3),
)
"""A metric's display unit by its name's suffix, for the ones :data:`METRICS` does not name (a network rig's per element)."""


def metric_label(name: str) -> Label:
    """The label of metric ``name`` (words and display unit): :data:`METRICS`', else from its name's suffix
    (:data:`SUFFIX_DISPLAY`: ``rms_xr_front_m`` -> "rms xr front [mm]"), else its name, a count or a ratio."""
    known = METRICS.get(name)
    if known is not None:
        return known
    for suffix, unit, factor in SUFFIX_DISPLAY:
        if name.endswith(suffix):
            return Label(name.removesuffix(suffix).replace("_", " "), unit, factor)
    return Label(name.replace("_", " "))


def scenario_words(loaded, dims: list[str]) -> str:
    """The excitation and the controller a sweep's variants share, for a picture's title: ``Table 7.3 row 2 sum of sines
    (11, 12, 13 rad/s) x 0.5; fixed valve voltage (swept)``; what a swept key changes is said to be swept."""
    scenario = loaded.scenario
    swept_excitation = [d for d in dims if d == "excitation" or d.startswith("excitation.")]
    excitation = scenario.excitation.words() + (
        f" ({', '.join(parameter_label(d).words for d in swept_excitation)} swept)" if swept_excitation else ""
    )
    config = scenario.controller
    kind = str(getattr(config, "type", "controller"))
    if "controller" in dims:
        controller = "controllers swept"
    elif kind == "fixed":
        controller = "fixed valve voltage (swept)" if "controller.voltage" in dims else f"fixed valve at {config.voltage:g} V"
    else:
        tuned = [parameter_label(d).words for d in dims if d.startswith("controller.")]
        controller = f"{kind} controller" + (f" ({', '.join(tuned)} swept)" if tuned else "")
    return f"{excitation}; {controller}"
