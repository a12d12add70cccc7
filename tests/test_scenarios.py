"""Shipped scenario files, determinism, and units in ``--set`` overrides."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from twin.api import is_network, run_scenario
from twin.rig.description.channels import metric_names
from twin.run import metrics as metrics_mod
from twin.run.simulation import Simulation
from twin.scenario import ScenarioError, load
from twin.scenario.metric_names import METRIC_NAMES, TIMING_METRICS
from twin.util.units import GALLON, INCH, PSI

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted(p for p in (ROOT / "scenarios").rglob("*.toml") if "sweeps" not in p.relative_to(ROOT / "scenarios").parts)
SHORT = ["duration=1.5", "settle_time=0"]
WALL_CLOCK = {"wall_time_s", "realtime_factor"}


def _id(path: Path) -> str:
    return str(path.relative_to(ROOT / "scenarios"))


def _run(path: Path, overrides: list[str]):
    """The shortened run's result and metrics: a network rig's through the run API (its own metrics), the single
    circuit's through the simulation. Load changes past the shortened end are dropped (tests/test_network.py runs them)."""
    loaded = load(path, overrides + (["events=[]"] if load(path).scenario.events else []))
    if is_network(loaded):
        run = run_scenario(loaded)
        return run.result, run.metrics
    result = Simulation(loaded).run(progress=False)
    return result, metrics_mod.compute(result)


def _metric_names(path: Path) -> set[str]:
    loaded = load(path)
    return set(metric_names(loaded.rig_description)) if is_network(loaded) else set(METRIC_NAMES) - set(TIMING_METRICS)


def test_the_thesis_experiments_are_shipped():
    names = {p.name for p in (ROOT / "scenarios" / "thesis").glob("*.toml")}
    for w in ("5", "8.5", "11", "14.1", "25", "30"):
        assert {f"sine_1in_{w}rads_closed.toml", f"sine_1in_{w}rads_fixed7v.toml"} <= names
    for a in ("0.2", "0.3", "0.4", "0.5", "0.6", "0.7"):
        assert f"step_{a}in_closed.toml" in names
    assert "swept_sine_0.3in_6.5v.toml" in names


@pytest.mark.parametrize("path", SCENARIOS, ids=_id)
def test_scenario_validates_and_runs_shortened(path):
    full = load(path)
    assert full.scenario.duration > 0
    text = path.read_text()
    assert text.lstrip().startswith("#"), "each scenario opens with a comment saying what it reproduces"

    result, metrics = _run(path, SHORT)
    assert result.status == "completed", [e.as_dict() for e in result.events if e.terminal]
    assert result.sim_time_s == pytest.approx(1.5)
    assert set(metrics) == _metric_names(path)  # every metric; the timing ones are an external controller's
    for name, value in metrics.items():
        if name == "isolation_ratio" and metrics["rms_xd_m"] == 0:
            continue  # the table held still: the ratio is undefined
        if name.startswith("relevel_time_"):
            continue  # never left its band in 1.5 s without a load change: 0; NaN if it drifted out (both honest)
        if name == "stroke_needed_m" and metrics["bumpstop_hits"] > 0:
            assert math.isnan(value)  # the stops cut the stroke short: what it needs is unknown (physics.free_stroke tells)
            continue
        assert math.isfinite(value), f"{name} = {value}"
    # every expectation can be judged (its metric exists and has a value)
    verdicts = metrics_mod.judge(metrics, full.scenario.expect)
    assert all(v["value"] is not None for v in verdicts)


@pytest.mark.parametrize("path", [p for p in SCENARIOS if "thesis" in p.parts], ids=_id)
def test_thesis_scenarios_are_consistent(path):
    s = load(path).scenario
    assert s.physics.model == "physical"
    assert s.controller.type in ("closed", "fixed", "hybrid")
    if s.excitation.type == "sine":
        assert s.excitation.amplitude == pytest.approx(1 * INCH)
        assert s.settle_time >= s.excitation.ramp_time > 0
        if s.controller.type == "fixed":
            assert s.controller.voltage == 7.0
    if s.excitation.type == "step":
        assert 0 < s.excitation.rise_time <= 0.05
        assert s.excitation.time == pytest.approx(0.5)


def test_same_seed_gives_identical_metrics():
    path = ROOT / "scenarios" / "thesis" / "sine_1in_11rads_fixed7v.toml"
    overrides = SHORT + ["rig.sensors.noise_rms='5 mV'"]
    (r1, m1), (r2, m2) = _run(path, overrides), _run(path, overrides)
    assert {k: v for k, v in m1.items() if k not in WALL_CLOCK} == {k: v for k, v in m2.items() if k not in WALL_CLOCK}
    for name in r1.channels:
        np.testing.assert_array_equal(r1.channels[name], r2.channels[name], err_msg=name)


def test_different_seed_changes_the_sensor_noise():
    path = ROOT / "scenarios" / "thesis" / "sine_1in_11rads_fixed7v.toml"
    overrides = SHORT + ["rig.sensors.noise_rms='5 mV'"]
    r1, _ = _run(path, overrides + ["seed=1"])
    r2, _ = _run(path, overrides + ["seed=2"])
    for name in ("sensor_xs_v", "sensor_xd_v", "sensor_ps_v"):
        diff = r1.channels[name] - r2.channels[name]
        assert np.std(diff) > 1e-3, name  # two independent 5 mV noises differ by ~7 mV RMS


def test_no_noise_means_seed_does_not_matter():
    path = ROOT / "scenarios" / "thesis" / "sine_1in_11rads_fixed7v.toml"
    overrides = SHORT + ["rig.sensors.noise_rms=0"]
    r1, _ = _run(path, overrides + ["seed=1"])
    r2, _ = _run(path, overrides + ["seed=2"])
    np.testing.assert_array_equal(r1.channels["sensor_xs_v"], r2.channels["sensor_xs_v"])


# --------------------------------------------------------------------------- units in overrides
DEFAULT = ROOT / "scenarios" / "default.toml"


@pytest.mark.parametrize(
    "item, get, expected",
    [
        ("rig.accumulator.volume='10 gal'", lambda s: s.rig.accumulator.volume, 10 * GALLON),
        ("rig.accumulator.volume=10 gal", lambda s: s.rig.accumulator.volume, 10 * GALLON),  # unquoted, as a shell passes it
        ("rig.accumulator.volume=0.02", lambda s: s.rig.accumulator.volume, 0.02),  # bare number = SI
        ("rig.accumulator.volume='20 L'", lambda s: s.rig.accumulator.volume, 0.02),
        ("rig.operating.spring_pressure='71.2 psi'", lambda s: s.rig.operating.spring_pressure, 71.2 * PSI),
        ("rig.carrier.mass='506 lb'", lambda s: s.rig.carrier.mass, 506 * 0.45359237),
        ("rig.pipe.diameter='9.5 mm'", lambda s: s.rig.pipe.diameter, 0.0095),
        ("rig.valve.bandwidth='2 Hz'", lambda s: s.rig.valve.bandwidth, 2.0),  # a Hz key stays in Hz
        ("physics.rate='4 kHz'", lambda s: s.physics.rate, 4000.0),
        ("duration='2 min'", lambda s: s.duration, 120.0),
        ("controller={type='fixed', voltage='7000 mV'}", lambda s: s.controller.voltage, 7.0),
        ("rig.valve.rate_limit='20 1/s'", lambda s: s.rig.valve.rate_limit, 20.0),  # a reciprocal unit
        ("rig.thesis.kcr_slope='0.5 1/V'", lambda s: s.rig.thesis.kcr_slope, 0.5),
        ("rig.valve.bandwidth='31.4159 rad/s'", lambda s: s.rig.valve.bandwidth, 31.4159 / (2 * math.pi)),  # an angle per second on a Hz key
        ("rig.shaker.bandwidth='600 rpm'", lambda s: s.rig.shaker.bandwidth, 10.0),
        ("rig.operating.spring_pressure='71.2 psia'", lambda s: s.rig.operating.spring_pressure, 71.2 * PSI),
        ("rig.spring.max_pressure_gauge='100 psig'", lambda s: s.rig.spring.max_pressure_gauge, 100 * PSI),  # a gauge key takes psig
        ("excitation={type='sine', amplitude='0.3 in', frequency='11 rad/s', phase='90 deg'}", lambda s: s.excitation.phase, math.pi / 2),
        ("rig.gas.temperature='20 degC'", lambda s: s.rig.gas.temperature, 293.15),
        ("controller={type='hybrid', m='200 rad/s'}", lambda s: s.controller.m, 200.0),  # a 1/s key is not counted in cycles
        ("excitation={type='iso8608', road_class='C', speed='10 m/s', n_min='0.628 rad/m'}", lambda s: s.excitation.n_min, 0.628 / (2 * math.pi)),
    ],
)
def test_override_units(item, get, expected):
    assert get(load(DEFAULT, [item]).scenario) == pytest.approx(expected, rel=1e-12)


def test_sine_units():
    sine = ["excitation={type='sine', amplitude='0.3 in', frequency='11 rad/s'}"]
    s = load(DEFAULT, sine).scenario
    assert s.excitation.amplitude == pytest.approx(0.3 * INCH)
    assert s.excitation.frequency == pytest.approx(11.0)
    s = load(DEFAULT, sine + ["excitation.frequency='2 Hz'"]).scenario
    assert s.excitation.frequency == pytest.approx(2 * math.pi * 2)  # cycles per second on an angular key
    s = load(DEFAULT, sine + ["excitation.amplitude='1 in'", "excitation.frequency=8.5"]).scenario
    assert (s.excitation.amplitude, s.excitation.frequency) == (pytest.approx(INCH), 8.5)


def test_later_override_wins_and_file_is_untouched():
    loaded = load(DEFAULT, ["rig.carrier.mass=200", "rig.carrier.mass='300 kg'"])
    assert loaded.scenario.rig.carrier.mass == 300.0
    assert load(DEFAULT).scenario.rig.carrier.mass == pytest.approx(229.6)


@pytest.mark.parametrize(
    "item, words",
    [
        ("rig.operating.spring_pressure='56.5 psig'", ("rig.operating.spring_pressure", "absolute pressure", "gauge")),
        ("rig.operating.spring_pressure='56.5psig'", ("rig.operating.spring_pressure", "absolute pressure", "gauge")),
        ("expect=[{metric='ps_max_pa', max='100 psig'}]", ("expect", "absolute pressure")),
        ("rig.operating.accumulator_pressure='10 psi'", ("operating.accumulator_pressure", "above the ambient")),
        ("rig.spring.volume0=1e-9", ("spring", "volume", "positive")),
    ],
)
def test_physically_impossible_rig_values_are_refused(item, words):
    with pytest.raises(ScenarioError) as err:
        load(DEFAULT, [item])
    assert all(w in str(err.value) for w in words), str(err.value)


def test_override_problem_names_the_set_item():
    with pytest.raises(ScenarioError) as err:
        load(DEFAULT, ["rig.accumulator.volume='5 kg'"])
    message = str(err.value)
    assert "rig.accumulator.volume" in message and "--set rig.accumulator.volume='5 kg'" in message
    assert "\n" not in message


def test_expectation_bounds_take_units_of_their_metric():
    expect = ["expect=[{metric='max_abs_xr_m', max='5 mm'}, {metric='ps_max_pa', min='60 psi'}, {metric='isolation_ratio', max=1.5}]"]
    bounds = [(e.metric, e.min, e.max) for e in load(DEFAULT, expect).scenario.expect]
    assert bounds == [("max_abs_xr_m", None, pytest.approx(0.005)), ("ps_max_pa", pytest.approx(60 * PSI), None), ("isolation_ratio", None, 1.5)]
    with pytest.raises(ScenarioError, match=r"max: expected a bound in m"):
        load(DEFAULT, ["expect=[{metric='max_abs_xr_m', max='5 psi'}]"])


def test_a_physics_rate_too_slow_for_the_rig_is_refused():
    with pytest.raises(ScenarioError, match=r"physics.rate: expected at least 500 Hz"):
        load(DEFAULT, ["physics.rate='200 Hz'", "controller.rate='100 Hz'"])
