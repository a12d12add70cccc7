"""``twin fit`` and ``--calibration FILE`` (issue 14, item 3): parameters recovered from synthetic records within 5 %
with standard errors that cover the truth, a pair the model only sees as a product flagged as unidentifiable, the
parameter file used by every command, and bad input one line with exit 2, nothing written outside --out."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from twin.cli import main
from twin.measured import load_map
from twin.measured.fit import fit, parse_parameters
from twin.measured.synth import PERTURBATION, make_records
from twin.rig.params import RigParams, calibration_choice
from twin.scenario import ScenarioError, load

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "default.toml"
COMMON = 'settle_time = "0 s"\nseed = 1\n[physics]\nrate = "2 kHz"\nmodel = "physical"\n'


def sweep(duration: float) -> str:
    """A 0.3 in log sweep 0.8-4 Hz with the valve held at 6.5 V (partly open: the accumulator and the valve take part)."""
    return (
        f'name = "sweep"\nduration = "{duration} s"\n{COMMON}[excitation]\ntype = "swept_sine"\namplitude = "0.3 in"\nf_start = "0.8 Hz"\n'
        f'f_stop = "4 Hz"\nsweep_time = "{duration - 0.5} s"\nspacing = "log"\nramp_time = "0.5 s"\n'
        '[controller]\ntype = "fixed"\nvoltage = "6.5 V"\nrate = "1 kHz"\n'
    )


def step(duration: float) -> str:
    """A 0.5 in base step (20 ms rise) with the valve held at 7 V."""
    return (
        f'name = "step"\nduration = "{duration} s"\n{COMMON}[excitation]\ntype = "step"\namplitude = "0.5 in"\ntime = "0.3 s"\nrise_time = "20 ms"\n'
        '[controller]\ntype = "fixed"\nvoltage = "7 V"\nrate = "1 kHz"\n'
    )


def road(duration: float) -> str:
    """The Table 7.3 case 1 random road with the hybrid controller switching the valve."""
    return (
        f'name = "road"\nduration = "{duration} s"\n{COMMON}[excitation]\ntype = "sum_of_sines"\ntable = "7.3"\nrow = 1\nramp_time = "0.5 s"\n'
        '[controller]\ntype = "hybrid"\nmapping = 2\nrate = "1 kHz"\n'
    )


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """A 3 s swept sine and a 3 s step, synthetic CSV records of the perturbed rig."""
    folder = tmp_path_factory.mktemp("records")
    for name, text in (("sweep", sweep(3.0)), ("step", step(3.0))):
        make_records(text, folder, name=name, formats=("csv",))
    truth = json.loads((folder / "synthetic_step.truth.json").read_text())["parameters"]
    return folder, truth


def test_one_parameter_recovered_within_5_percent_and_its_standard_error_covers_the_truth(short):
    folder, truth = short
    others = [f"{k}={v!r}" for k, v in truth.items() if k != "rig.spring.bag_damping"]  # the other two at their truth
    result = fit(
        [folder / "synthetic_step.csv", folder / "synthetic_sweep.csv"],
        load_map(folder / "synthetic.map.toml"),
        "rig.spring.bag_damping",
        overrides=others,
        workers=1,
    )
    (estimate,), (se,) = result.x, result.standard_errors
    true = truth["rig.spring.bag_damping"]
    start = result.parameters[0].start
    assert abs(start - true) / true > 0.3  # it starts far: the calibrated 256 N s/m against the true 179
    assert abs(estimate - true) / true < 0.05, (estimate, true)
    assert 0 < se < 0.05 * true and abs(estimate - true) < 3 * se, (estimate, se, true)
    assert result.uncertainty.identifiable and result.uncertainty.findings == []


def test_two_parameters_that_only_enter_as_a_product_are_flagged(short):
    """The valve's full-open area is Cd * pi/4 * d^2 (twin/rig/pneumatics/flow.py): no record separates Cd from the orifice diameter."""
    folder, _ = short
    result = fit(
        [folder / "synthetic_sweep.csv"],
        load_map(folder / "synthetic.map.toml"),
        "rig.valve.discharge_coefficient,rig.valve.orifice_diameter",
        workers=1,
        max_evaluations=3,
    )
    unc = result.uncertainty
    assert not unc.identifiable
    assert unc.correlation[0, 1] < -0.95 and unc.collinearity_index > 15, (unc.correlation, unc.collinearity_index)
    text = " ".join(unc.findings)
    assert "rig.valve.discharge_coefficient and rig.valve.orifice_diameter are not separately identifiable" in text
    assert "near-zero singular value" in text
    # d(Cd d^2) = 0: Cd rising as d falls leaves the area, and the fit, unchanged. The undetermined change is dCd/Cd = -2 dd/d,
    # reported relative to the start values: +1 for Cd against -0.5 (d/d0) / (Cd/Cd0) for d
    found = re.search(r"\+1\.00 drig\.valve\.discharge_coefficient ([-+]\d\.\d\d) drig\.valve\.orifice_diameter", text)
    assert found, text
    (cd, d), (cd0, d0) = result.x, (p.start for p in result.parameters)
    assert float(found.group(1)) == pytest.approx(-0.5 * (d / d0) / (cd / cd0), abs=0.03)


@pytest.mark.slow
def test_three_parameters_from_three_records(tmp_path):
    """The issue's check: a swept sine, a step and a random road (4 s each) give back the three perturbed parameters."""
    for name, text in (("sweep", sweep(4.0)), ("step", step(4.0)), ("road", road(4.0))):
        make_records(text, tmp_path, name=name, formats=("csv",))
    truth = json.loads((tmp_path / "synthetic_road.truth.json").read_text())["parameters"]
    assert set(truth) == set(PERTURBATION)
    keys = ",".join(truth)
    result = fit([tmp_path / f"synthetic_{n}.csv" for n in ("sweep", "step", "road")], load_map(tmp_path / "synthetic.map.toml"), keys, workers=1)
    for p, estimate, se in zip(result.parameters, result.x, result.standard_errors):
        true = truth[p.key]
        assert abs(estimate - true) / true < 0.05, (p.key, estimate, true)
        assert abs(estimate - true) < 3 * se, (p.key, estimate, se, true)
    assert result.uncertainty.identifiable, result.uncertainty.findings


def test_the_parameter_file_is_used_by_run_replay_and_python(short, tmp_path, capsys, monkeypatch):
    folder, truth = short
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "fit"
    code = main(
        [
            "fit",
            str(folder / "synthetic_step.csv"),
            "--map",
            str(folder / "synthetic.map.toml"),
            "--params",
            "rig.spring.bag_damping=100:400",
            "--set",
            f"rig.valve.discharge_coefficient={truth['rig.valve.discharge_coefficient']!r}",
            "--max-evaluations",
            "8",
            "--out",
            str(out),
            "--progress",
            "off",
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "rig.spring.bag_damping" in printed and "std. error" in printed and "synthetic" in printed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit"] and sorted(p.name for p in out.iterdir()) == ["fit.json", "parameters.toml"]
    path = out / "parameters.toml"
    import tomllib

    data = tomllib.loads(path.read_text())
    entry = data["rig"]["spring"]["bag_damping"]
    assert entry["stage"] == "fit" and entry["standard_error"] > 0 and (entry["lower"], entry["upper"]) == (100.0, 400.0)
    meta = data["meta"]
    assert meta["base"] in ("calibrated", "built-in") and meta["channels"] == ["xs_m", "ps_pa"] and meta["synthetic"] is True
    assert len(meta["record_sha256"][0]) == 64 and meta["twin_version"] and meta["date"]
    # the file chooses the rig everywhere: Python keyword, scenario loading, the environment for workers, and the commands
    value = entry["value"]
    assert RigParams.build(calibration=path).spring.bag_damping == pytest.approx(value)
    assert load(DEFAULT, calibration=str(path)).scenario.rig.spring.bag_damping == pytest.approx(value)
    assert load(DEFAULT, calibration=path).calibration == path.resolve()
    monkeypatch.setenv("TWIN_CALIBRATION", str(path))
    assert load(DEFAULT).scenario.rig.spring.bag_damping == pytest.approx(value) and calibration_choice() == path.resolve()
    monkeypatch.delenv("TWIN_CALIBRATION")
    calibrated = RigParams.build(calibration=True)
    other = RigParams.build(calibration=path)
    if meta["base"] == "calibrated":  # the parameters it did not fit come from its base
        assert other.valve.discharge_coefficient == calibrated.valve.discharge_coefficient
    replayed = tmp_path / "fit" / "replay"
    args = ["replay", str(folder / "synthetic_step.csv"), "--map", str(folder / "synthetic.map.toml"), "--calibration", str(path)]
    assert main([*args, "--out", str(replayed), "--progress", "off"]) == 0
    assert "bag_damping = " + repr(value) not in (replayed / "scenario.toml").read_text()  # chosen as a set, not written as a --set
    resolved = json.loads((replayed / "scenario.resolved.json").read_text())
    assert resolved["rig"]["spring"]["bag_damping"] == pytest.approx(value)
    assert "frf" in json.loads((replayed / "replay.json").read_text())


BAD_FILES = [
    ("[rig.spring.bag_damping\nvalue = 1\n", ("not a TOML parameter file",)),
    ("[meta]\nbase = 'mine'\n[rig.spring.bag_damping]\nvalue = 1.0\n", ("meta.base", "built-in, calibrated")),
    ("[meta]\ndate = 'x'\n", ("rig", "expected [rig.<group>.<name>] tables")),
    ("[rig.springs.bag_damping]\nvalue = 1.0\n", ("rig.springs", "groups")),
    ("[rig.spring.bag_dampng]\nvalue = 1.0\n", ("rig.spring.bag_dampng", "no such parameter")),
    ("[rig.spring.bag_damping]\nvalue = 'soft'\n", ("rig.spring.bag_damping.value", "N*s/m")),
    ("[rig.spring.bag_damping]\nvalue = -5.0\n", ("rig.spring.bag_damping.value",)),
    ("[rig.valve.discharge_coefficient]\nvalue = 3.0\n", ("rig.valve.discharge_coefficient.value",)),
]


@pytest.mark.parametrize(("text", "parts"), BAD_FILES)
def test_a_bad_parameter_file_is_one_line_exit_2_naming_file_and_key(text, parts, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    for command in (["check", str(DEFAULT)], ["characterize", "static", "--out", str(tmp_path / "out")]):
        assert main([*command, "--calibration", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"twin: error: {path}") and all(part in err for part in parts), err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError, match="bad.toml"):
        load(DEFAULT, calibration=path)


def test_a_missing_parameter_file_is_one_line_exit_2(tmp_path, capsys):
    assert main(["check", str(DEFAULT), "--calibration", str(tmp_path / "none.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.toml: no such parameter file" in err


@pytest.mark.parametrize(
    ("params", "parts"),
    [
        ("rig.valve.cd", ("--params: rig.valve.cd", "no such parameter")),
        ("valve.discharge_coefficient", ("--params: valve.discharge_coefficient", "rig.<group>.<name>")),
        ("rig.valve.laminar_resistance --calibration off", ("rig.valve.laminar_resistance", "its value is 0", "LOW:HIGH")),
        ("rig.accumulator.volume=2_gal", ("rig.accumulator.volume", "LOW:HIGH")),
        ("rig.accumulator.volume=8gal:2gal", ("rig.accumulator.volume", "LOW < HIGH")),
        ("rig.accumulator.volume=2V:8V", ("rig.accumulator.volume", "bounds")),
        ("rig.valve.discharge_coefficient=0.1:2", ("rig.valve.discharge_coefficient", "possible values")),
        ("rig.spring.bag_damping,rig.spring.bag_damping", ("rig.spring.bag_damping", "given twice")),
    ],
)
def test_cli_fit_bad_params_are_one_line_exit_2_nothing_written(short, params, parts, tmp_path, capsys, monkeypatch):
    folder, _ = short
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    params, *extra = params.split(" ")  # the built-in set, where that resistance is 0
    code = main(
        ["fit", str(folder / "synthetic_step.csv"), "--map", str(folder / "synthetic.map.toml"), "--params", params, "--out", str(out), *extra]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("twin: error: ") and all(part in err for part in parts), err
    assert list(tmp_path.iterdir()) == []


def test_cli_fit_bad_channels_and_records_are_one_line_exit_2(short, tmp_path, capsys, monkeypatch):
    folder, _ = short
    monkeypatch.chdir(tmp_path)
    base = ["fit", "--map", str(folder / "synthetic.map.toml"), "--params", "rig.spring.bag_damping", "--out", str(tmp_path / "out")]
    cases = [
        ([str(folder / "synthetic_step.csv"), "--channels", "xs,speed"], ("--channels: speed",)),
        ([str(folder / "synthetic_step.csv"), "--channels", "xd"], ("--channels: xd", "drive the replay")),
        ([str(tmp_path / "none.csv")], ("none.csv", "no such record file")),
    ]
    for extra, parts in cases:
        assert main([*base[:1], *extra, *base[1:]]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and all(part in err for part in parts), err
    assert list(tmp_path.iterdir()) == []


def test_default_bounds_and_the_parameter_limits():
    loaded = load(DEFAULT, calibration=False)
    (cd,) = parse_parameters("rig.valve.discharge_coefficient", loaded)
    assert (cd.start, cd.lower, cd.upper) == pytest.approx((0.02, 0.02 / 3, 0.06))
    (volume,) = parse_parameters("rig.accumulator.volume=2 gal:8 gal", loaded)
    assert (volume.lower, volume.upper) == pytest.approx((2 * 3.785411784e-3, 8 * 3.785411784e-3))
    (slope,) = parse_parameters("rig.spring.aeff_slope", loaded)  # negative: the span keeps its sign
    assert (slope.lower, slope.upper) == pytest.approx((-0.063, -0.007))
    assert np.isfinite(slope.scale) and slope.scale == pytest.approx(0.021)


def test_records_of_different_lengths_fit_as_their_concatenation(tmp_path):
    """Issue 27 item 1: three records whose lengths do not divide one another (2, 2.7 and 3.4 s) fit in one call; the
    residual vector is each record's residuals one after the other, and the correlation time pools the blocks by
    their own sizes (the equal split that crashed on these lengths is gone)."""
    from twin.measured.fit import channel_names, pooled_correlation_time, residuals
    from twin.measured.replay import DEFAULT_SCENARIO, prepare, track

    for name, duration in (("a", 2.0), ("b", 2.7), ("c", 3.4)):
        make_records(step(duration) if name != "b" else sweep(duration), tmp_path, name=name, formats=("csv",))
    channel_map = load_map(tmp_path / "synthetic.map.toml")
    paths = [tmp_path / f"synthetic_{n}.csv" for n in ("a", "b", "c")]
    truths = json.loads((tmp_path / "synthetic_a.truth.json").read_text())["parameters"]
    others = [f"{k}={v!r}" for k, v in truths.items() if k != "rig.spring.bag_damping"]  # the other two at their truth
    result = fit(paths, channel_map, "rig.spring.bag_damping", overrides=others, workers=1)
    assert result.x[0] == pytest.approx(truths["rig.spring.bag_damping"], rel=0.05)

    from twin.api import load_scenario

    scenario = load_scenario(DEFAULT_SCENARIO, others)
    names = channel_names(None)
    measured = [prepare(p, channel_map, scenario.scenario.controller.rate) for p in paths]
    sizes = [m.channels[n].size for m in measured for n in names]
    assert len(set(sizes)) == 3  # an equal split would cut them wrongly (or, where the sum does not divide, fail)
    norms = [{n: float(np.sqrt(np.mean(np.square(m.channels[n] - np.mean(m.channels[n]))))) for n in names} for m in measured]
    drives = [track(m, scenario) for m in measured]
    task = {"scenario": scenario, "calibration": calibration_choice(None), "parameters": result.parameters, "channels": names, "controller": False}
    together = residuals(result.x, {**task, "measured": measured, "norms": norms, "drives": drives})
    by_hand = np.concatenate(
        [residuals(result.x, {**task, "measured": [m], "norms": [nm], "drives": [d]}) for m, nm, d in zip(measured, norms, drives)]
    )
    np.testing.assert_array_equal(together, by_hand)
    taus = [2.0, 5.0, 1.0, 3.0, 4.0, 6.0]
    blocks = np.split(together, np.cumsum(sizes)[:-1])
    pooled = pooled_correlation_time(together, sizes, taus)
    assert pooled * np.sum(together**2) == pytest.approx(sum(t * np.sum(b**2) for t, b in zip(taus, blocks)))
