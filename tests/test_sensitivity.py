"""Issue 31 item 2: ``mode = "sobol"`` and ``mode = "morris"`` (SALib) over a sweep's ranges: a parameter the runs do
not depend on gets no index, one they do gets it, the sample size is judged, bad input is one line before any run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import twin.sweep as sweep
from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
SET = ["duration='1.5 s'", "settle_time='0.5 s'", "controller={type='fixed', voltage='7 V', rate='1 kHz'}"]
VOLTAGE = {"key": "controller.voltage", "min": "5 V", "max": "9 V"}
NOISE = {"key": "rig.sensors.noise_rms", "min": "0 V", "max": "0.01 V"}  # a fixed voltage reads no transducer: no effect


def _spec(mode: str, **extra) -> dict:
    return {"name": mode, "base": str(ROOT / "scenarios" / "default.toml"), "set": SET, "mode": mode, "samples": 8, "seed": 2,
            "metrics": ["rms_as_wk_m_s2", "max_abs_xr_m"], "parameter": [VOLTAGE, NOISE], **extra}  # fmt: skip


def test_sobol_indices_find_the_parameter_that_matters_and_the_one_that_does_not(tmp_path):
    run = sweep.run(sweep.load(_spec("sobol")), tmp_path / "sobol", workers=2, plots=True)
    assert len(run.rows) == 8 * (2 + 2) and run.counts["completed"] == 32
    found = json.loads((tmp_path / "sobol" / "sensitivity.json").read_text())["metrics"]
    for metric in ("rms_as_wk_m_s2", "max_abs_xr_m"):
        voltage, noise = (found[metric]["parameters"][k] for k in ("controller.voltage", "rig.sensors.noise_rms"))
        assert voltage["ST"] > 0.8 and noise["ST"] == pytest.approx(0.0, abs=1e-12) and noise["S1"] == pytest.approx(0.0, abs=1e-12)
        assert found[metric]["enough"] == (found[metric]["widest_interval"] <= 0.1)
    assert (tmp_path / "sobol" / "plots" / "sensitivity_rms_as_wk_m_s2.png").stat().st_size > 15_000
    assert "controller.voltage" in (tmp_path / "sobol" / "sensitivity.csv").read_text()


def test_morris_effects_find_them_too(tmp_path):
    sweep.run(sweep.load(_spec("morris", samples=4)), tmp_path / "morris", workers=2, plots=False)
    found = json.loads((tmp_path / "morris" / "sensitivity.json").read_text())["metrics"]["rms_as_wk_m_s2"]["parameters"]
    assert found["controller.voltage"]["mu_star"] > 0.05 and found["rig.sensors.noise_rms"]["mu_star"] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"parameter": [VOLTAGE, {"key": "rig.accumulator.volume", "values": ["2 gal", "5 gal"]}]},
            "needs a range (min, max) for rig.accumulator.volume",
        ),
        ({"metrics": ["rms_as_wk"]}, "metrics: 'rms_as_wk' is not a metric of these runs (did you mean 'rms_as_wk_m_s2'?)"),
        ({"samples": 12}, "samples: expected a power of 2 for Sobol' sampling"),
        ({"levels": 3}, "levels: expected an even whole number >= 2"),
        ({"samples": None}, "samples: missing required key"),
    ],
)
def test_what_a_sensitivity_study_cannot_take_is_one_line_before_any_run(tmp_path, change, message):
    import tomli_w

    table = {k: v for k, v in {**_spec("sobol"), **change}.items() if v is not None}
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(table))
    code, _, err = _cli("sweep", str(path), "--out", str(tmp_path / "out"))
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out" / "results.csv").exists()
