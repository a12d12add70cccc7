"""``twin.linearize``: the twin about its operating point as a python-control ``StateSpace`` to design with.

Built on :func:`twin.analysis.linearize.plant` (the ``physical`` model's equations at static equilibrium with the valve
held at a voltage: carrier, spring gas, accumulator gas, temperatures), chosen inputs and outputs by name:

* inputs: ``xd`` (base displacement [m]; the base velocity it brings through the bag's damping and the spring's volume
  change is absorbed by the standard change of state z -> z - B1 Xd, so the states are shifted deviations, named
  ``<state>~``) or ``vd`` (base velocity [m/s]; the base displacement is then a state, ``xd``, and every state is a
  physical deviation), and ``valve_flow`` (a mass flow [kg/s] from the spring to the accumulator on top of the valve
  path's own ``G (Ps - Pr)``: the valve as an actuator). The valve's *voltage* is no input a linear model can have: it
  sets the conductance G, and the flow G (Ps - Pr) is zero at the operating point where Ps = Pr, so its first-order
  gain is zero (the valve is a bilinear actuator); it is the fixed setting ``voltage``.
* outputs: ``xs`` [m], ``vs`` [m/s], ``xr`` = Xs - Xd [m], ``as`` = Xs'' [m/s^2] (not with ``xd`` as the input: the bag's
  damping passes the base velocity straight to the carrier's acceleration, so ``as`` over ``xd`` is improper),
  ``ps`` and ``pr`` (deviations of the spring's and the accumulator's pressure [Pa]) and ``dp`` = Ps - Pr [Pa].

``scaled=True`` divides every state, input and output by a nominal magnitude (:data:`SCALES`, by unit: 1 cm, 0.1 m/s,
1 m/s^2, 10 kPa, 1 K, 1 g/s, 1 % of the spring's gas mass) so that LQR, Kalman and H-infinity solvers meet numbers near 1
rather than kg beside Pa; ``model.scaling`` holds the factors (physical = factor x scaled) to undo it. The object
carries ``units`` (per input, output and state name), ``operating_point`` (voltage, opening, conductance, pressures,
gas masses, temperature) and ``linearization`` (how the valve path's conductance and the dry friction were taken:
tangent or describing function at a stated amplitude).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..scenario import ScenarioError

INPUTS = {"xd": "m", "vd": "m/s", "valve_flow": "kg/s"}
OUTPUTS = {"xs": "m", "vs": "m/s", "xr": "m", "as": "m/s^2", "ps": "Pa", "pr": "Pa", "dp": "Pa"}
STATE_UNITS = {"xs": "m", "vs": "m/s", "ms": "kg", "ts": "K", "tr": "K", "xd": "m"}
SCALES = {"m": 0.01, "m/s": 0.1, "m/s^2": 1.0, "Pa": 1e4, "K": 1.0, "kg/s": 1e-3}
"""Nominal magnitudes by unit for ``scaled=True`` (a gas mass state: 1 % of the spring's gas mass at the operating point)."""


def linearize(
    scenario: Any,
    *,
    voltage: float | str | None = None,
    inputs: Sequence[str] = ("xd",),
    outputs: Sequence[str] = ("xs",),
    pressure_amplitude: float | str | None = None,
    stroke_amplitude: float | str | None = None,
    scaled: bool = False,
    overrides: Any = (),
    calibration: Any = None,
):
    """The twin of ``scenario`` (anything :func:`twin.load_scenario` takes, with ``overrides`` and ``calibration``)
    linearized with the valve held at ``voltage`` (a number [V] or a quantity; None: the scenario's fixed voltage, 0 V
    for a closed valve) as a ``control.StateSpace`` from ``inputs`` to ``outputs`` (see the module's description).

    ``pressure_amplitude`` (Pa or a quantity): take the valve path's conductance as the describing function of a
    sinusoidal pressure difference of that amplitude instead of its tangent at dP -> 0 (which overstates what the
    path passes at any real swing). ``stroke_amplitude`` (m or a quantity): the dry frictions as the equivalent
    viscous damping at that stroke (else left out: they have no linearization). ScenarioError (one line) for what
    cannot be linearized.
    """
    import control

    from ..api import load_scenario
    from .linearize import plant, valve_opening

    loaded = load_scenario(scenario, overrides, calibration=calibration)
    if loaded.is_network:
        raise ScenarioError(
            "linearize: the scenario runs a described network rig; its linear modes at trim are twin.analysis.network_modes "
            "(twin rig show lists them); twin.linearize is the single-spring rig's"
        )
    params = loaded.scenario.rig
    volts = _operating_voltage(loaded, voltage)
    inputs, outputs = _names(inputs, INPUTS, "inputs"), _names(outputs, OUTPUTS, "outputs")
    base = [name for name in inputs if name in ("xd", "vd")]
    if len(base) > 1:
        raise ScenarioError("linearize: inputs: give the base motion once, as xd (displacement) or vd (velocity)")
    if "as" in outputs and "xd" in inputs:
        raise ScenarioError(
            "linearize: outputs: as over xd is improper (the bag's damping passes the base velocity straight to the carrier's "
            "acceleration); take the base velocity as the input: inputs=('vd', ...)"
        )
    d_amp = None if pressure_amplitude is None else _quantity(pressure_amplitude, "Pa", "pressure_amplitude")
    x_amp = None if stroke_amplitude is None else _quantity(stroke_amplitude, "m", "stroke_amplitude")
    pl = plant(params, volts, d_amp, x_amp)
    a, b0, b1, bq = pl.a, pl.b[:, 0], pl.b[:, 1], pl.b[:, 2]
    n = a.shape[0]
    row = {name: i for i, name in enumerate(pl.states)}
    p0 = params.equilibrium_pressure()
    # outputs of the plant's own coordinates z (and xd, vd, q): y = cz z + cxd xd + cvd vd + cq q
    cz = {"xs": _unit_row(n, row["xs"]), "vs": _unit_row(n, row["vs"]), "ps": pl.c[1], "dp": pl.c[2]}
    cxd = {"xs": 0.0, "vs": 0.0, "ps": pl.d[1, 0], "dp": pl.d[2, 0]}
    cz["xr"], cxd["xr"] = cz["xs"], -1.0
    cz["pr"], cxd["pr"] = cz["ps"] - cz["dp"], cxd["ps"] - cxd["dp"]
    cz["as"], cxd["as"] = a[row["vs"]], b0[row["vs"]]
    cvd = dict.fromkeys(OUTPUTS, 0.0) | {"as": b1[row["vs"]]}
    cq = dict.fromkeys(OUTPUTS, 0.0) | {"as": bq[row["vs"]]}
    if "vd" in inputs:  # physical states plus the base displacement
        big_a = np.block([[a, b0.reshape(n, 1)], [np.zeros((1, n + 1))]])
        columns = {"vd": np.append(b1, 1.0), "valve_flow": np.append(bq, 0.0)}
        c = np.array([np.append(cz[y], cxd[y]) for y in outputs])
        d = np.array([[{"vd": cvd[y], "valve_flow": cq[y]}[u] for u in inputs] for y in outputs])
        states = [*pl.states, "xd"]
    else:  # z = x + b1 xd: x' = a x + (a b1 + b0) xd + bq q; y = cz x + (cz b1 + cxd) xd + cq q
        big_a = a
        columns = {"xd": a @ b1 + b0, "valve_flow": bq}
        c = np.array([cz[y] for y in outputs])
        d = np.array([[{"xd": float(cz[y] @ b1) + cxd[y], "valve_flow": cq[y]}[u] for u in inputs] for y in outputs])
        states = [s if not np.any(b1[row[s]]) else f"{s}~" for s in pl.states]
    b = np.column_stack([columns[u] for u in inputs])
    units = {name: STATE_UNITS[name.rstrip("~")] for name in states} | {u: INPUTS[u] for u in inputs} | {y: OUTPUTS[y] for y in outputs}
    ms0 = p0 * (params.spring.volume0 + params.pipe.valve_position * params.pipe_volume()) / (params.gas.gas_constant * params.gas.temperature)
    scaling: dict[str, float] = {}
    if scaled:
        scaling = {name: (0.01 * ms0 if units[name] == "kg" else SCALES[units[name]]) for name in [*states, *inputs, *outputs]}
        tx = np.array([scaling[s] for s in states])
        tu = np.array([scaling[u] for u in inputs])
        ty = np.array([scaling[y] for y in outputs])
        big_a = big_a * tx[None, :] / tx[:, None]
        b = b * tu[None, :] / tx[:, None]
        c = c * tx[None, :] / ty[:, None]
        d = d * tu[None, :] / ty[:, None]
    model = control.ss(
        big_a, b, c, d, inputs=list(inputs), outputs=list(outputs), states=states, name="twin"
    )  # the voltage is in operating_point (a name may hold no ".")
    model.units = units
    model.scaling = scaling
    model.operating_point = {
        "voltage_v": volts,
        "opening": valve_opening(params, volts),
        "conductance_kg_per_s_pa": pl.conductance,
        "spring_pressure_pa": p0,
        "accumulator_pressure_pa": params.accumulator_start_pressure() if pl.conductance == 0 else p0,
        "spring_gas_mass_kg": ms0,
        "temperature_k": params.gas.temperature,
        "model": "physical",
        "scenario": loaded.scenario.name,
    }
    model.linearization = {
        "conductance": "tangent at dP -> 0" if d_amp is None else f"describing function at a pressure difference of {d_amp:g} Pa amplitude",
        "pressure_amplitude_pa": d_amp,
        "dry_friction": "left out" if x_amp is None else f"equivalent viscous damping at a stroke of {x_amp:g} m amplitude",
        "stroke_amplitude_m": x_amp,
        "states": "physical deviations" if "vd" in inputs else "deviations shifted by B1 Xd (named <state>~ where shifted)",
        "scaled": bool(scaled),
    }
    return model


def unscale(model):
    """The physical-unit model of a ``scaled=True`` linearization (its ``scaling`` undone); the model itself if unscaled."""
    import control

    if not model.scaling:
        return model
    tx = np.array([model.scaling[s] for s in model.state_labels])
    tu = np.array([model.scaling[u] for u in model.input_labels])
    ty = np.array([model.scaling[y] for y in model.output_labels])
    a = model.A * tx[:, None] / tx[None, :]
    b = model.B * tx[:, None] / tu[None, :]
    c = model.C * ty[:, None] / tx[None, :]
    d = model.D * ty[:, None] / tu[None, :]
    out = control.ss(a, b, c, d, inputs=model.input_labels, outputs=model.output_labels, states=model.state_labels, name=model.name)
    out.units, out.scaling = dict(model.units), {}
    out.operating_point, out.linearization = dict(model.operating_point), {**model.linearization, "scaled": False}
    return out


def modes(model) -> list[dict[str, float]]:
    """The model's poles as a table: per pole (one of a complex pair) its real and imaginary parts [rad/s], natural
    frequency [rad/s and Hz] and damping ratio (1 for a real pole, its time constant [s] instead of a frequency)."""
    out = []
    for p in sorted(np.linalg.eigvals(model.A), key=lambda p: (abs(p), p.imag)):
        if p.imag < -1e-9:
            continue
        wn = abs(p)
        out.append(
            {
                "real": float(p.real),
                "imag": float(p.imag),
                "wn_rad_s": float(wn),
                "wn_hz": float(wn / (2 * math.pi)),
                "zeta": float(-p.real / wn) if wn > 0 else math.nan,
                "time_constant_s": float(-1.0 / p.real) if p.imag <= 1e-9 and p.real < 0 else math.nan,
            }
        )
    return out


def _operating_voltage(loaded, voltage: float | str | None) -> float:
    from ..util.units import UnitError

    if voltage is None:
        controller = loaded.scenario.controller
        kind = getattr(controller, "type", "")
        if kind == "fixed":
            return float(controller.voltage)
        if kind == "closed":
            return 0.0
        raise ScenarioError(f"linearize: voltage: the scenario's controller ({kind}) moves the valve; give the voltage to hold it at (voltage=6.0)")
    try:
        volts = _number(voltage, "V")
    except (ValueError, TypeError, UnitError) as err:
        raise ScenarioError(f"linearize: voltage: expected a voltage (6.0 or '6 V'), got {voltage!r} ({err})") from None
    if not 0.0 <= volts <= 10.0:
        raise ScenarioError(f"linearize: voltage: expected 0 to 10 V (the valve driver's range), got {volts:g} V")
    return volts


def _number(value: float | str, unit: str) -> float:
    """A bare number (also as text: ``"6"``) in ``unit``, or a quantity with its unit (``"6 V"``)."""
    from ..util.units import to_si

    try:
        return float(value)
    except ValueError:
        return to_si(str(value), unit)


def _quantity(value: float | str, unit: str, key: str) -> float:
    from ..util.units import UnitError

    try:
        number = _number(value, unit)
    except (ValueError, TypeError, UnitError) as err:
        raise ScenarioError(f"linearize: {key}: expected a number in {unit} or a quantity, got {value!r} ({err})") from None
    if not number > 0 or not math.isfinite(number):
        raise ScenarioError(f"linearize: {key}: expected a positive amplitude, got {number:g} {unit}")
    return number


def _names(given: Sequence[str] | str, known: dict[str, str], key: str) -> list[str]:
    names = [n.strip() for n in given.split(",")] if isinstance(given, str) else [str(n) for n in given]
    if not names:
        raise ScenarioError(f"linearize: {key}: expected one or more of {', '.join(known)}")
    for name in names:
        if name == "valve_voltage" and key == "inputs":
            raise ScenarioError(
                "linearize: inputs: valve_voltage has no linear effect at the operating point (it sets the path's conductance G, "
                "and the flow G (Ps - Pr) is zero where Ps = Pr): take valve_flow, the valve as a flow command, and hold the "
                "voltage with voltage=..."
            )
        if name not in known:
            raise ScenarioError(f"linearize: {key}: unknown {name!r}; expected some of {', '.join(known)}")
    if len(set(names)) != len(names):
        raise ScenarioError(f"linearize: {key}: a name given twice in {', '.join(names)}")
    return names


def _unit_row(n: int, i: int) -> np.ndarray:
    row = np.zeros(n)
    row[i] = 1.0
    return row
