"""A run's response for the side-by-side pictures (twin.files.report.response): the transmissibility against known
linear systems, the time window, and where they are drawn (compare.png, a sweep's frf.csv / frf.png, the heat map's
relative colour scale and titles)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from scipy import signal

from twin.files.report import response
from twin.sweep import plots

FS = 1000.0


def _second_order(wn: float, zeta: float):
    """Xs/Xd of a base-excited mass on a spring and damper: (2 zeta wn s + wn^2) / (s^2 + 2 zeta wn s + wn^2)."""
    return signal.TransferFunction([2 * zeta * wn, wn**2], [1, 2 * zeta * wn, wn**2])


def _channels(xd: np.ndarray, xs: np.ndarray) -> dict[str, np.ndarray]:
    t = np.arange(xd.size) / FS
    return {"t_s": t, "xd_m": xd, "xs_m": xs, "xr_m": xs - xd, "as_m_s2": np.gradient(np.gradient(xs, t), t)}


def test_the_welch_transmissibility_of_a_random_base_matches_the_linear_system():
    system = _second_order(2 * math.pi * 1.8, 0.2)
    rng = np.random.default_rng(7)
    t = np.arange(int(120 * FS)) / FS
    xd = signal.sosfilt(signal.butter(4, 8.0, fs=FS, output="sos"), rng.standard_normal(t.size)) * 1e-3
    _, xs, _ = signal.lsim(system, xd, t)
    h = response.transmissibility(_channels(xd, xs), settle_time_s=5.0)
    assert isinstance(h, response.Transmissibility) and h.method == "welch"
    f, m, ok = np.array(h.f_hz), np.array(h.magnitude), np.array(h.coherent)
    assert ok.sum() > 50 and f[ok].min() < 0.5 and f[ok].max() > 5  # the band the base excites, coherent
    _, exact = signal.freqresp(system, 2 * math.pi * f[ok])
    error = np.abs(m[ok] / np.abs(exact) - 1)  # Welch H1 of a linear system: its own |H|, to the estimate's random error
    assert np.median(error) < 0.015 and np.max(error) < 0.08  # ~13 segments at coherence 0.9: sqrt((1 - g2) / (2 n g2)) ~ 6 %
    phase_error = np.array(h.phase_deg)[ok] - np.degrees(np.angle(exact))
    assert np.median(np.abs(phase_error)) < 1.0 and np.max(np.abs(phase_error)) < 4.0
    assert h.resolution_hz == pytest.approx(FS / 2**14)


def test_a_sum_of_sines_is_measured_at_its_own_frequencies():
    t = np.arange(int(60 * FS)) / FS
    lines = (11 / (2 * math.pi), 12 / (2 * math.pi), 13 / (2 * math.pi))  # the default job's three sines, 0.16 Hz apart
    gains = (2.0, 1.5, 0.8)
    lags = (-0.3, -0.9, -1.6)
    xd = sum(a * np.sin(2 * math.pi * f * t) for a, f in zip((6.35e-3, 3.8e-3, 2.5e-3), lines))
    xs = sum(a * g * np.sin(2 * math.pi * f * t + p) for a, f, g, p in zip((6.35e-3, 3.8e-3, 2.5e-3), lines, gains, lags))
    from twin.excitation.sines import SumOfSinesExcitation

    components = [{"amplitude": a, "frequency": w} for a, w in zip((6.35e-3, 3.8e-3, 2.5e-3), (11.0, 12.0, 13.0))]
    excitation = SumOfSinesExcitation(type="sum_of_sines", components=components)
    h = response.transmissibility(_channels(xd, xs), 5.0, excitation)
    assert isinstance(h, response.Transmissibility) and h.method == "lines" and all(h.coherent)
    assert h.f_hz == pytest.approx(list(lines))
    assert h.magnitude == pytest.approx(list(gains), rel=5e-3)
    assert h.phase_deg == pytest.approx(list(np.degrees(lags)), abs=0.5)


def test_a_swept_sine_gives_a_curve_from_the_whole_windows_spectra():
    from twin.excitation.sines import SweptSineExcitation

    system = _second_order(2 * math.pi * 1.8, 0.2)
    sweep = SweptSineExcitation(type="swept_sine", amplitude=2e-3, f_start=0.5, f_stop=6.5, sweep_time=30.0, ramp_time=0.5)
    t = np.arange(int(32 * FS)) / FS
    xd = sweep.generate(t, 0, None)[0]
    _, xs, _ = signal.lsim(system, xd, t)
    h = response.transmissibility(_channels(xd, xs), 1.0, sweep)
    assert isinstance(h, response.Transmissibility) and h.method == "sweep" and math.isnan(h.coherence[0])
    f, m, ok = np.array(h.f_hz), np.array(h.magnitude), np.array(h.coherent)
    band = ok & (f > 0.8) & (f < 6.0)
    assert band.sum() == pytest.approx(24 * math.log2(6.0 / 0.8), abs=3)  # a curve of 1/24 octave bands
    _, exact = signal.freqresp(system, 2 * math.pi * f[band])
    assert np.max(np.abs(m[band] / np.abs(exact) - 1)) < 0.03


def test_what_has_no_transmissibility_says_why():
    t = np.arange(200) / FS
    assert "fewer than the" in response.transmissibility(_channels(np.sin(t), np.sin(t)), 0.0)
    still = np.zeros(4000)
    assert "does not move" in response.transmissibility(_channels(still, still), 0.0)
    assert "no Xd and Xs" in response.transmissibility({"t_s": np.arange(4000) / FS}, 0.0)


def test_the_window_is_the_last_seconds_thinned_to_a_picture():
    xd = np.sin(np.arange(int(20 * FS)) / FS)
    w = response.window(_channels(xd, 2 * xd))
    assert w is not None and set(w.traces) == {"xs_m", "xr_m", "as_m_s2"}
    assert w.t_s[-1] == pytest.approx(20 - 1 / FS) and w.t_s[0] == pytest.approx(17 - 1 / FS, abs=2e-3)
    assert len(w.t_s) <= response.WINDOW_POINTS and all(len(v) == len(w.t_s) for v in w.traces.values())
    again = response.Response.from_dict(json.loads(json.dumps(response.Response(None, w).as_dict())))
    assert again.window == w and again.transmissibility is None


def test_excitations_describe_themselves_and_give_their_lines():
    import twin

    default = twin.load_scenario("scenarios/default.toml").scenario.excitation
    assert default.words() == "Table 7.3 row 2 sum of sines (11, 12, 13 rad/s)"
    assert response.excitation_lines_hz(default) == pytest.approx([11 / (2 * math.pi), 12 / (2 * math.pi), 13 / (2 * math.pi)])
    road = twin.load_scenario("scenarios/default.toml", {"excitation": {"type": "iso8608", "road_class": "C", "speed": "20 m/s"}}).scenario.excitation
    assert road.words() == "ISO 8608 class C road at 20 m/s" and response.excitation_lines_hz(road) == ()


def test_the_heat_map_colours_relative_change_on_a_scale_of_at_least_ten_per_cent():
    grid = np.array([[1.00, 1.01], [1.02, 1.03]])
    colours, limits, relative = plots._relative(grid.ravel(), grid)
    assert relative and colours[1, 1] == pytest.approx(3.0) and limits == (0.0, plots.MIN_RELATIVE_SPAN)  # 3 % looks like 3 %
    wide = np.array([[1.0, 3.0]])
    assert plots._relative(wide.ravel(), wide)[1] == pytest.approx((0.0, 200.0))
    hits = np.array([[0.0, 4.0]])
    assert plots._relative(hits.ravel(), hits)[1:] == ((0.0, 4.0), False)  # a count from zero: its own values


def _grid_rows() -> list[dict]:
    from twin.scenario.metric_names import METRIC_NAMES

    rows = []
    for i, volume in enumerate((0.004, 0.02)):
        for j, volts in enumerate((5.0, 8.0)):
            row = {"status": "completed", "rig.accumulator.volume": volume, "controller.voltage": volts, "variant": 2 * i + j + 1}
            row.update({m: 0.5 + 0.01 * (i + 2 * j) for m in METRIC_NAMES})
            row.update(bumpstop_hits=0, rms_xd_m=0.002)
            rows.append(row)
    return rows


def test_the_heat_map_is_comfort_first_and_lists_what_did_not_vary(monkeypatch, tmp_path):
    figures: list = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    dims = ["rig.accumulator.volume", "controller.voltage"]
    plots.heatmap(tmp_path, dims, _grid_rows(), {}, title="acc: Table 7.3 row 2 sum of sines; fixed valve voltage (swept)")
    (fig,) = figures
    titles = [a.get_title() for a in fig.axes if a.get_title()]
    assert titles[0].startswith("Wk-weighted RMS acceleration") and titles[1].startswith("vibration dose value")
    assert not any(t.startswith("bump-stop hits") for t in titles)
    head = fig._suptitle.get_text()
    assert "fixed valve voltage (swept)" in head and "the same in every variant: bump-stop hits 0" in head
    bars = [a.get_ylabel() for a in fig.axes if a.get_ylabel().startswith("% above the lowest")]
    assert "% above the lowest (0.5-0.53 m/s²)" in bars


def test_scenario_words_name_the_excitation_and_what_the_sweep_varies():
    import twin
    from twin.sweep.labels import scenario_words

    loaded = twin.load_scenario("scenarios/default.toml", {"controller": {"type": "fixed", "voltage": "6.5 V"}})
    assert scenario_words(loaded, ["rig.accumulator.volume"]).endswith("; fixed valve at 6.5 V")
    assert scenario_words(loaded, ["controller.voltage"]).endswith("; fixed valve voltage (swept)")
    hybrid = twin.load_scenario("scenarios/default.toml")
    assert (
        scenario_words(hybrid, ["controller.m"])
        == "Table 7.3 row 2 sum of sines (11, 12, 13 rad/s); hybrid controller (sliding-surface slope m swept)"
    )


SWEEP = """
name = "tiny_frf"
base = "{base}"
set = ["duration='9 s'", "settle_time='1 s'",
       'excitation={{type="swept_sine", amplitude="2 mm", f_start="0.8 Hz", f_stop="4 Hz", sweep_time="8 s", ramp_time="0.5 s"}}',
       'controller={{type="fixed", voltage="6.5 V", rate="1 kHz"}}']
{frf}
[[parameter]]
key = "controller.voltage"
values = ["5 V", "8 V"]
"""


@pytest.fixture(scope="module")
def tiny_frf(tmp_path_factory):
    from pathlib import Path

    from twin import sweep

    folder = tmp_path_factory.mktemp("frf")
    base = Path("scenarios/default.toml").resolve()
    spec = sweep.load(SWEEP.format(base=base, frf="frf = true"))
    return sweep.run(spec, folder / "out", workers=1, progress=False), spec, base


def test_a_sweep_with_frf_writes_each_variants_transmissibility(tiny_frf):
    run, _, _ = tiny_frf
    assert [r["status"] for r in run.rows] == ["completed", "completed"]
    with open(run.out / "frf.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert {"variant", "controller.voltage", "controller.voltage [V]", "f_hz", "f_rad_s", "magnitude", "phase_deg", "coherent"} <= set(table[0])
    for variant in (1, 2):
        mine = [r for r in table if r["variant"] == str(variant) and r["coherent"] == "True"]
        assert len(mine) >= 5  # a curve over the swept band
        near = min(mine, key=lambda r: abs(float(r["f_hz"]) - 1.0))
        assert 0.8 < float(near["magnitude"]) < 2.5  # below and around the rig's ~1.7 Hz resonance it passes the base motion
        assert float(near["f_rad_s"]) == pytest.approx(2 * math.pi * float(near["f_hz"]))
    assert (run.out / "plots" / "frf.png").stat().st_size > 10_000
    assert json.loads((run.out / "sweep.json").read_text())["frf"] is True


def test_a_cached_variant_without_its_transmissibility_is_run_again(tiny_frf, tmp_path):
    import shutil

    from twin import sweep

    run, _, base = tiny_frf
    out = tmp_path / "again"
    shutil.copytree(run.out, out)
    again = sweep.run(sweep.load(SWEEP.format(base=base, frf="frf = true")), out, workers=1, progress=False, plots=False)
    assert (again.reused, again.executed) == (2, 0)
    for entry in (out / "cache").glob("*.json"):
        data = json.loads(entry.read_text())
        data.pop("frf")
        entry.write_text(json.dumps(data))
    third = sweep.run(sweep.load(SWEEP.format(base=base, frf="frf = true")), out, workers=1, progress=False, plots=False)
    assert (third.reused, third.executed) == (0, 2) and (out / "frf.csv").exists()
    plain = sweep.run(sweep.load(SWEEP.format(base=base, frf="")), out, workers=1, progress=False, plots=False)
    assert plain.reused == 2  # a sweep without frf takes the cached rows as they are


def test_frf_in_a_sweep_file_must_be_true_or_false(tmp_path):
    from twin import sweep
    from twin.sweep.spec import SweepError

    with pytest.raises(SweepError, match="frf: expected true or false, got 'yes'"):
        sweep.load(SWEEP.format(base="scenarios/default.toml", frf='frf = "yes"'))


def test_compare_rows_carry_the_response_and_compare_png_draws_it(tmp_path):
    import twin.compare as compare
    from twin.compare_bars import plot_metrics

    results = compare.run("scenarios/default.toml", ["closed", "fixed:9V"], workers=1, overrides={"duration": "12 s"})
    for _, row in results:
        h = row["response"].transmissibility
        assert h.method == "lines" and len(h.f_hz) == 3 and row["response"].window is not None
    (_, closed), (_, open_valve) = results
    assert closed["response"].transmissibility.magnitude[0] > 2 * open_valve["response"].transmissibility.magnitude[0]  # on the resonance
    files = compare.write(list(results), tmp_path)
    assert "response" not in json.loads(files[1].read_text())[0]
    assert plot_metrics([(v.label, r) for v, r in results], tmp_path / "compare.png", "default", stroke_m=0.0508)
    assert (tmp_path / "compare.png").stat().st_size > 20_000
