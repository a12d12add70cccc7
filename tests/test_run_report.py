"""The run's pictures, its JUnit report, the verdict warnings, bare-number warnings and the run's provenance."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from junitparser import JUnitXml

import twin
from tests.test_cli import GOOD, _cli, _write
from twin.files.provenance import git_commit
from twin.files.report import cautions, plot_digest, run_plots
from twin.util.units import GALLON

ROOT = Path(__file__).resolve().parent.parent
HITS_STOPS = ROOT / "scenarios/thesis/sine_1in_8.5rads_closed.toml"  # shipped: expects isolation >= 1, PASSES, hits the stops twice
STEP = ROOT / "scenarios/thesis/step_0.2in_closed.toml"  # shipped: 5 s, one expectation, inside the stops, isolation 0.97
FAILING = GOOD.replace(
    'voltage = "6.5 V"\n', 'voltage = "6.5 V"\n[[expect]]\nmetric = "max_abs_xr_m"\nmax = "1 mm"\n[[expect]]\nmetric = "bumpstop_hits"\nmax = 0\n'
)


def _png(path: Path) -> tuple[int, int]:
    """Width and height [px] of a PNG file, checking its signature and its last chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and data[-8:-4] == b"IEND"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


# --------------------------------------------------------------------------- pictures
def test_a_run_folder_holds_both_pictures_small_enough_for_a_ci_artifact_also_without_recordings(tmp_path):
    run = twin.run_scenario(STEP, out=tmp_path / "run", record=False)
    for name in run_plots.PLOT_FILES:
        path = tmp_path / "run" / name
        assert _png(path) == ((900, 900) if name == "summary.png" else (810, 810))  # five panels (the carrier acceleration too); four (phase)
        assert 20_000 < path.stat().st_size < 200_000, name  # drawn (not an empty canvas), and CI-artifact sized
    assert run.notes == []


def test_plots_false_and_no_plots_skip_the_pictures_and_nothing_else(tmp_path, capsys):
    twin.run_scenario(GOOD, out=tmp_path / "api", plots=False, record=False)
    assert not any((tmp_path / "api" / name).exists() for name in run_plots.PLOT_FILES) and (tmp_path / "api" / "metrics.json").exists()
    code, _, _ = _cli(["run", _write(tmp_path, GOOD), "--out", tmp_path / "cli", "--no-plots", "--no-record", "--progress", "off"], capsys)
    assert code == 0 and sorted(p.name for p in (tmp_path / "cli").iterdir()) == [
        "metrics.json",
        "scenario.resolved.json",
        "scenario.toml",
        "timeseries.npz",
    ]


def test_a_run_too_short_for_a_spectrum_gets_the_summary_and_a_note(tmp_path, capsys):
    text = GOOD.replace('duration = "1 s"', 'duration = "1 s"\nsettle_time = "0.9 s"')  # 101 samples after the settle time (0.9 s to 1 s)
    code, out, _ = _cli(["run", _write(tmp_path, text), "--out", tmp_path / "run", "--no-record", "--progress", "off"], capsys)
    assert code == 0 and (tmp_path / "run" / "summary.png").exists() and not (tmp_path / "run" / "spectra.png").exists()
    assert "  note: no spectra.png: 101 samples after the settle time, fewer than the 256 a spectrum needs" in out.splitlines()


def test_a_figure_that_cannot_be_drawn_is_a_note_and_the_metrics_and_recordings_are_written(tmp_path, monkeypatch):
    def broken(picture):
        raise RuntimeError("no font\nfound")

    monkeypatch.setitem(run_plots.DRAW, run_plots.SUMMARY_NAME, broken)
    run = twin.run_scenario(GOOD, out=tmp_path)
    assert run.notes == ["plots not written: RuntimeError: no font found"]
    assert json.loads((tmp_path / "metrics.json").read_text())["passed"] is True and (tmp_path / "log.mcap").exists()


def test_welch_matches_scipy_and_h1_of_a_known_filter():
    from scipy import signal

    rng = np.random.default_rng(3)
    x = rng.normal(size=40_000) + 2.0
    y = 0.5 * x + 0.25 * np.roll(x, 1)  # H(f) = 0.5 + 0.25 exp(-j 2 pi f / fs)
    f, pxx, pyy, pxy = plot_digest.welch(x, y, 1000.0, 4096)
    _, ref_xx = signal.welch(x, fs=1000.0, nperseg=4096)
    _, ref_xy = signal.csd(x, y, fs=1000.0, nperseg=4096)
    assert np.allclose(pxx, ref_xx, rtol=1e-10) and np.allclose(pxy, ref_xy, rtol=1e-10)
    expected = np.abs(0.5 + 0.25 * np.exp(-2j * np.pi * f / 1000.0))
    assert np.allclose(np.abs(pxy[1:-1]) / pxx[1:-1], expected[1:-1], rtol=0.02)


def test_the_envelope_keeps_every_peak_of_a_long_channel_in_time_order():
    t = np.arange(60_000) * 1e-3
    y = np.sin(2 * np.pi * 2.0 * t) * (1 + t / 60)
    y[12_345] = 9.0
    tt, yy = plot_digest.envelope(t, y, bins=1500)
    assert tt.size == 3000 and np.all(np.diff(tt) > 0) and yy.max() == 9.0 and yy.min() == y.min()


@pytest.mark.parametrize("n", [7, 2999, 60_001, 123_457])
def test_the_streamed_envelope_is_the_whole_array_s_whatever_the_chunks_and_keeps_every_peak(n):
    """Blocks fixed before the run (here for a run scheduled at 60 001 samples: a shorter one stopped early, a longer one
    going on): chunked in 777s or whole, the same bins, the same minima and maxima."""
    rng = np.random.default_rng(n)
    t, y = np.arange(n) * 1e-3, rng.normal(size=n)
    block = plot_digest.block_size(60_001)
    whole = plot_digest.envelope(t, y, block=block)
    env = plot_digest.Envelope(["y"], block)
    for lo in range(0, n, 777):
        env.add(t[lo : lo + 777], {"y": y[lo : lo + 777]})
    tt, yy = env.line("y")
    np.testing.assert_array_equal(tt, whole[0])
    np.testing.assert_array_equal(yy, whole[1])
    assert np.all(np.diff(tt) > 0) and yy.max() == y.max() and yy.min() == y.min() and tt.size <= 2 * (2 * 1500 + 2)
    assert set(zip(tt.tolist(), yy.tolist())) <= set(zip(t.tolist(), y.tolist()))  # samples of the run, nothing made up


@pytest.mark.parametrize("n", [300, 60_000, 65_536, 200_001])
def test_the_streamed_welch_estimate_is_the_whole_array_s(n):
    """Below 4 x 16384 samples kept and estimated whole; past that summed segment by segment: the same segments, window
    and overlap as the whole-array estimate, equal to rounding."""
    rng = np.random.default_rng(n)
    x = rng.normal(size=n) + 0.1
    y = 0.5 * x + 0.2 * rng.normal(size=n)
    nperseg = plot_digest.segment_length(n)
    assert nperseg == min(2**14, 2 ** int(np.log2(n // 4)))
    expected = plot_digest.welch(x, y, 1000.0, nperseg)
    sums = plot_digest.WelchSums()
    for lo in range(0, n, 5000):
        sums.add(x[lo : lo + 5000], y[lo : lo + 5000])
    *got, got_nperseg = sums.estimate(1000.0)
    assert got_nperseg == nperseg
    for a, b in zip(got, expected):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15 * np.max(np.abs(b)))


def test_a_streamed_run_s_digest_equals_the_whole_run_s(monkeypatch, tmp_path):
    """The digest a run folder gathers chunk by chunk (0.5 s chunks, bump-stop hits among them) draws what the whole
    arrays of the same run in memory give: the lines, the hit marks and the spectra."""
    import twin.run.simulation
    from twin.files.report.plot_digest import LINES, digest_of

    monkeypatch.setattr(twin.run.simulation, "CHUNK_S", 0.5)
    memory = twin.run_scenario(HITS_STOPS)
    whole = digest_of(memory.channels, memory.events, memory.result.settle_time_s)
    seen = []
    picture_of = run_plots.picture_of

    def seen_picture_of(run, digest=None):
        seen.append(digest)
        return picture_of(run, digest)

    monkeypatch.setattr(run_plots, "picture_of", seen_picture_of)
    twin.run_scenario(HITS_STOPS, out=tmp_path, record=False)
    (streamed,) = seen
    assert streamed.samples == whole.samples == memory.channels["t_s"].size and streamed.t_end == whole.t_end
    for name in LINES:
        for a, b in zip(streamed.line(name), whole.line(name)):
            np.testing.assert_array_equal(a, b, err_msg=name)
    hits = [e.time_s for e in memory.events if e.name == "bumpstop_hit"]
    at = np.clip(np.searchsorted(memory.channels["t_s"], hits), 0, memory.channels["t_s"].size - 1)
    assert len(hits) == 2
    for a, b in zip(streamed.hit_marks(), (memory.channels["t_s"][at], memory.channels["xr_m"][at])):
        np.testing.assert_array_equal(a, b)
    got, expected = streamed.spectra(), whole.spectra()
    assert not isinstance(got, str) and not isinstance(expected, str)
    for key, values in expected.items():
        np.testing.assert_allclose(got[key], values, rtol=1e-12, err_msg=key)


def test_log_ticks_are_1_2_5_steps_or_decades():
    assert run_plots.log_ticks(0.3, 6.0) == [0.5, 1.0, 2.0, 5.0]
    assert run_plots.log_ticks(1e-7, 1e3) == [1e-7, 1e-5, 1e-3, 0.1, 10.0, 1000.0]


def test_verdict_in_the_title():
    doc = {"status": "completed", "passed": True, "expectations": []}
    assert run_plots.verdict(doc) == "no expectations"
    doc["expectations"] = [{"passed": True}, {"passed": False}]
    assert run_plots.verdict({**doc, "passed": False}) == "FAIL (1/2 expectations held)"
    assert run_plots.verdict({**doc, "status": "interlock", "passed": False}) == "FAIL (interlock)"


def _spectra_picture(outlier: float = 1e4) -> tuple[run_plots.Picture, dict[str, np.ndarray]]:
    """A Picture whose spectra are a known resonance (1.7 Hz, damping 0.1) excited by a base PSD peaked there, coherent
    where the base is excited; one excited but incoherent bin (3 Hz) of |H1| = ``outlier`` and, past 20 Hz, H1 of
    numerical noise (the base PSD 1e-14 of its peak)."""
    f = np.fft.rfftfreq(4096, 1e-3)
    r = f / 1.7
    h = 1.0 / (1.0 - r**2 + 0.2j * r)
    pxx = 1e-4 * np.exp(-(((f - 1.7) / 0.8) ** 2)) + 1e-18
    excited = pxx >= 1e-6 * pxx.max()
    coherence = np.where(excited, 0.98, 0.05)
    h1 = np.abs(h).copy()
    odd = np.argmin(np.abs(f - 3.0))
    h1[odd], coherence[odd] = outlier, 0.2
    h1[f > 20] = 1e6
    data = {
        "f_hz": f,
        "pxx": pxx,
        "pyy": h1**2 * pxx,
        "h1": h1,
        "phase_deg": np.degrees(np.angle(h)),
        "coherence": coherence,
        "fs_hz": np.array(1000.0),
        "nperseg": np.array(4096),
    }
    empty = (np.empty(0), np.empty(0))
    doc = {"status": "completed", "passed": True, "expectations": [], "isolation_ratio": 0.8, "bumpstop_hits": 0}
    picture = run_plots.Picture(doc, "synthetic", "closed", "physical", 0.0, 0.0508, 9.0, (), empty, {}, 1.0, 10_000, data)
    return picture, data


def _axis(fig, ylabel: str):
    (ax,) = [ax for ax in fig.axes if ax.get_ylabel() == ylabel]
    return ax


def test_the_h1_panel_holds_its_coherent_values_and_no_bin_of_noise_sets_its_limits():
    picture, data = _spectra_picture()
    fig = run_plots.spectra_figure(picture)
    lo, hi = _axis(fig, "|H1| = |Xs/Xd| [1]").get_ylim()
    f = data["f_hz"]
    coherent = (data["coherence"] >= 0.5) & (f >= 0.5) & (f <= 6.5)
    values = data["h1"][coherent]
    assert coherent.sum() > 10 and lo < values.min() and values.max() < hi  # the resonance peak (|H1| 5.1) and its skirts
    assert hi < 5 * values.max() and hi < 1e3  # neither the incoherent 1e4 bin nor the noise past 20 Hz (1e6) set the top
    assert lo < 1.0 < hi  # |Xs/Xd| = 1 is on the panel
    # the same limits whatever the outlier's height: one bin does not move them
    assert run_plots.spectra_figure(_spectra_picture(outlier=1e8)[0]).axes[1].get_ylim() == pytest.approx((lo, hi))


def test_the_spectra_have_a_phase_panel_of_h1_in_degrees_solid_where_coherent():
    picture, data = _spectra_picture()
    fig = run_plots.spectra_figure(picture)
    ax = _axis(fig, "phase of H1 [°]")
    shown = (data["f_hz"] > 0) & (data["f_hz"] <= 50)
    solid = max(ax.get_lines(), key=lambda line: line.get_linewidth())
    y = np.asarray(solid.get_ydata(), dtype=float)
    coherent = (data["coherence"] >= 0.5)[shown]
    np.testing.assert_allclose(y[coherent], data["phase_deg"][shown][coherent], atol=1e-9)  # the cross spectrum's phase, degrees
    assert np.all(np.isnan(y[~coherent]))
    lo, hi = ax.get_ylim()
    assert lo <= y[coherent].min() and y[coherent].max() <= hi and (lo, hi) == (-180.0, 0.0)  # 0 to -180: a resonance passed
    assert len(fig.axes) == 4 and [a.get_ylabel() for a in fig.axes][3] == "coherence [1]"


def test_the_spectra_frequency_axis_is_hz_with_rad_s_on_top():
    picture, _ = _spectra_picture()
    fig = run_plots.spectra_figure(picture)
    assert fig.axes[-1].get_xlabel() == "frequency [Hz]" and fig.axes[0].get_xscale() == "log"
    (secondary,) = fig.axes[0].child_axes
    assert secondary.get_xlabel() == "angular frequency [rad/s]"
    fig.canvas.draw()  # the secondary axis takes its limits from the parent's when drawn
    np.testing.assert_allclose(secondary.get_xlim(), 2 * np.pi * np.array(fig.axes[0].get_xlim()), rtol=1e-12)
    assert run_plots.rad_s(1.0) == pytest.approx(2 * np.pi) and run_plots.hz(run_plots.rad_s(1.7)) == pytest.approx(1.7)


def test_a_spectrum_without_base_motion_is_drawn_saying_h1_is_undefined():
    import dataclasses

    picture, data = _spectra_picture()
    still = {**data, "pxx": np.zeros_like(data["pxx"]), "h1": np.full_like(data["h1"], np.nan), "coherence": np.full_like(data["h1"], np.nan)}
    fig = run_plots.spectra_figure(dataclasses.replace(picture, spectra=still))
    ax = _axis(fig, "|H1| = |Xs/Xd| [1]")
    assert [t.get_text() for t in ax.texts] == ["no base motion: H1 undefined"] and ax.get_legend() is None
    assert _axis(fig, "phase of H1 [°]").get_ylim() == (-180.0, 180.0)


def test_h1_limits_and_phase_limits():
    h1 = np.array([1.5, 2.0, 1.8, 50.0, 0.01, 3.0, 3.2, 2.9, 3.1, 3.0, 3.05, 2.95])
    coherent = np.array([True, True, True] + [False] * 9)
    excited = np.ones(h1.size, dtype=bool)
    lo, hi = run_plots.h1_limits(h1, coherent, excited, np.ones(h1.size, dtype=bool))
    assert lo < 1.0 and 3.2 < hi <= 2.0 * run_plots.H1_REACH * 1.5 and hi / lo >= 10  # the 50 and the 0.01 (one bin each) do not set them
    assert run_plots.h1_limits(h1, coherent & False, excited & False, excited) is None
    assert run_plots.phase_limits(np.array([-100.0, -20.0])) == (-135.0, 0.0)
    assert run_plots.phase_limits(np.array([-5.0, 5.0])) == (-45.0, 45.0)
    assert run_plots.phase_limits(np.array([-10.0, -30.0])) == (-45.0, 45.0)  # at least 90°: the extra 45° where the data is nearer the edge
    assert run_plots.phase_limits(np.array([np.nan])) == (-180.0, 180.0)
    wrapped = np.array([-170.0, 175.0, 160.0, 10.0])  # a coherent curve crossing -180, then an incoherent bin
    np.testing.assert_allclose(run_plots.coherent_phase(wrapped, np.array([True, True, True, False])), [-170.0, -185.0, -200.0, np.nan])


# --------------------------------------------------------------------------- JUnit
def test_junit_report_has_one_case_per_scenario_and_the_expectations_as_assertions(tmp_path, capsys):
    bad = _write(tmp_path, GOOD.replace('type = "fixed"', 'type = "nonsense"'), "bad.toml")
    scenarios = [STEP, HITS_STOPS, _write(tmp_path, FAILING, "failing.toml"), bad]
    report = tmp_path / "ci" / "junit.xml"
    code, _, _ = _cli(["run", *scenarios, "--out", tmp_path / "runs", "--no-record", "--no-plots", "--progress", "off", "--junit", report], capsys)
    assert code == 2  # the invalid file
    xml = JUnitXml.fromfile(str(report))
    (suite,) = list(xml)
    cases = {case.name: case for case in suite}
    assert suite.name == "twin run" and suite.tests == len(scenarios) == len(cases) and suite.failures == 1 and suite.errors == 1
    assertions = {name: int(case._elem.get("assertions")) for name, case in cases.items()}
    assert assertions == {"step_0.2in_closed": 1, "sine_1in_8.5rads_closed": 1, "failing": 2, "bad": 0}
    assert cases["step_0.2in_closed"].is_passed and cases["sine_1in_8.5rads_closed"].is_passed
    assert "bump stops 2 time(s)" in cases["sine_1in_8.5rads_closed"].system_err
    (failure,) = cases["failing"].result
    value = json.loads((tmp_path / "runs" / "failing" / "metrics.json").read_text())["max_abs_xr_m"]
    assert failure.type == "expectation" and failure.message == f"1 of 2 expectation(s) failed: max_abs_xr_m = {value:.6g} (expected <= 0.001)"
    (error,) = cases["bad"].result
    assert error.type == "ScenarioError" and "controller.type" in error.message


def test_junit_reports_a_run_stopped_by_an_interlock_as_a_failure(tmp_path, capsys):
    text = GOOD + '[rig.spring]\nmax_pressure_gauge = "60 psi"\n'
    report = tmp_path / "junit.xml"
    code, _, _ = _cli(["run", _write(tmp_path, text), "--out", tmp_path / "run", "--no-record", "--progress", "off", "--junit", report], capsys)
    (case,) = list(next(iter(JUnitXml.fromfile(str(report)))))
    (failure,) = case.result
    assert code == 1 and failure.type == "interlock" and failure.message.startswith("run stopped: spring_overpressure at ")


def test_junit_into_a_folder_is_a_one_line_usage_error(tmp_path, capsys):
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--junit", tmp_path], capsys)
    assert code == 2 and err.splitlines() == [
        f"twin: error: --junit {tmp_path}: expected a file the JUnit XML report can be written to: {tmp_path} is a folder, expected a file"
    ]


# --------------------------------------------------------------------------- warnings
def test_a_shipped_scenario_that_passes_while_hitting_the_stops_warns(tmp_path, capsys):
    code, out, err = _cli(["run", HITS_STOPS, "--out", tmp_path, "--no-record", "--no-plots", "--progress", "off"], capsys)
    assert code == 0 and "=> PASSED" in out
    assert err.splitlines() == [
        "twin: warning: sine_1in_8.5rads_closed: PASSED its 1 expectation(s) while hitting the bump stops 2 time(s) "
        "(max |Xr| 51.0 mm, stops at ±50.8 mm): its metrics include the impacts",
        "twin: warning: sine_1in_8.5rads_closed: PASSED its 1 expectation(s) with isolation ratio 2.62 > 1: the carrier moved more than the base "
        "(RMS Xs/Xd); near the rig's resonance every valve setting amplifies, so judge it against the passive ones: "
        f"twin compare {HITS_STOPS} --controllers closed,fixed:9V",
    ]
    assert json.loads((tmp_path / "metrics.json").read_text())["warnings"] == [line.removeprefix("twin: warning: ") for line in err.splitlines()]


def test_the_rig_s_natural_frequencies_are_the_linear_twin_s():
    from twin.analysis.linear_twin import modes
    from twin.rig.linear_plant import natural_frequency_hz

    loaded = twin.load_scenario(GOOD)
    rig = loaded.scenario.rig
    for volts in (0.0, rig.valve.full_voltage):
        lightest = min((m for m in modes(twin.linearize(GOOD, voltage=volts)) if m["zeta"] < 1), key=lambda m: m["zeta"])
        assert natural_frequency_hz(rig, volts) == pytest.approx(lightest["wn_hz"], rel=1e-12)
    opened, closed = cautions.resonance_hz(loaded)
    assert 1.3 < opened < closed < 1.8  # docs/controllers-yours.md: open 8.2-8.9 rad/s, closed 10.8 rad/s


def test_an_isolation_ratio_above_1_says_where_the_sine_sits_against_the_computed_resonance():
    loaded = twin.load_scenario(GOOD)  # an 11 rad/s sine
    opened, closed = cautions.resonance_hz(loaded)
    band = f"{opened:.3g} Hz valve open to {closed:.3g} Hz closed"
    assert (
        cautions.isolation_note(loaded, {"isolation_ratio": 1.5}) == f"(> 1: the {11 / (2 * np.pi):.3g} Hz sine sits on the rig's resonance, {band})"
    )
    for ratio in (1.0, 0.97, None, float("nan")):
        assert cautions.isolation_note(loaded, {"isolation_ratio": ratio}) == ""
    below = twin.load_scenario(GOOD.replace('"11 rad/s"', '"5 rad/s"'))
    above = twin.load_scenario(GOOD.replace('"11 rad/s"', '"25 rad/s"'))
    assert "the 0.796 Hz sine sits below the rig's resonance" in cautions.isolation_note(below, {"isolation_ratio": 1.2})
    assert "the 3.98 Hz sine sits above the rig's resonance" in cautions.isolation_note(above, {"isolation_ratio": 1.2})
    default = twin.load_scenario(ROOT / "scenarios/default.toml")  # Table 7.3 case 2: 11, 12 and 13 rad/s
    assert cautions.isolation_note(default, {"isolation_ratio": 1.908}).startswith("(> 1: the 1.75-2.07 Hz sines sit on the rig's resonance, ")
    swept = twin.load_scenario(ROOT / "scenarios/thesis/swept_sine_0.3in_6.5v.toml")
    assert cautions.isolation_note(swept, {"isolation_ratio": 1.2}) == f"(> 1: the 0.5-6.5 Hz sweep crosses the rig's resonance, {band})"
    step = twin.load_scenario(STEP)
    assert cautions.isolation_note(step, {"isolation_ratio": 1.2}) == f"(> 1: the carrier moved more than the base; the rig's resonance is {band})"


def test_the_console_summary_and_the_headline_say_what_a_ratio_above_1_means(tmp_path, capsys):
    code, out, _ = _cli(["run", _write(tmp_path, GOOD), "--out", tmp_path / "run", "--no-record", "--no-plots", "--progress", "off"], capsys)
    ratio = json.loads((tmp_path / "run" / "metrics.json").read_text())["isolation_ratio"]
    note = cautions.isolation_note(twin.load_scenario(GOOD), {"isolation_ratio": ratio})
    assert code == 0 and ratio > 1 and f"  isolation RMS Xs/Xd      {ratio:.3f} {note}" in out.splitlines()
    doc = {"isolation_ratio": ratio, "rms_xs_m": 0.01, "rms_as_wk_m_s2": 0.7, "max_abs_xr_m": 0.03, "bumpstop_hits": 0}
    first, second = run_plots.headline(doc, note).split("\n")
    assert first.startswith(f"isolation ratio {ratio:.3f}   RMS Xs 10.00 mm") and second == "isolation ratio " + note[1:-1]
    assert run_plots.headline(doc).startswith(f"isolation ratio {ratio:.3f} (> 1: compare the passive valve)   ")  # no note given
    assert "\n" not in run_plots.headline({**doc, "isolation_ratio": 0.97}, "")
    run = twin.run_scenario(STEP)  # isolation 0.97: no note, on the console nor in the picture
    assert run.metrics["isolation_ratio"] < 1 and cautions.isolation_note(run.loaded, run.document) == ""
    assert run_plots.picture_of(run).isolation_note == ""


def test_the_isolation_note_imports_no_analysis_app_nor_scipy_optimize():
    code = (
        "import sys, twin; from twin.files.report.cautions import isolation_note; "
        f"n = isolation_note(twin.load_scenario({str(ROOT / 'scenarios/default.toml')!r}), {{'isolation_ratio': 1.9}}); "
        "print(n.startswith('(> 1: the 1.75'), sorted(m for m in sys.modules if m.startswith(('scipy.optimize', 'control', 'twin.analysis'))))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout.split() == ["True", "[]"]


def test_a_run_inside_the_stops_that_isolates_has_no_warnings_nor_one_that_failed(tmp_path):
    assert twin.run_scenario(STEP).warnings == []
    failed = twin.run_scenario(FAILING)
    assert not failed.passed and failed.metrics["isolation_ratio"] > 1 and failed.warnings == []


def test_near_an_interlock_is_within_5_percent_of_the_rig_s_own_limits():
    loaded = twin.load_scenario(GOOD)
    pa = loaded.scenario.rig.gas.ambient_pressure
    psi = 6894.757293168361
    quiet = {"ps_max_pa": pa + 113 * psi, "pr_max_pa": pa + 50 * psi, "max_abs_xr_m": 0.0529}
    assert cautions.near_interlocks(loaded, quiet) == []  # 113 < 0.95 x 120 psi (valve), 52.9 < 0.95 x 55.8 mm
    near = {"ps_max_pa": pa + 119 * psi, "pr_max_pa": pa + 50 * psi, "max_abs_xr_m": 0.0531}
    assert cautions.near_interlocks(loaded, near) == [
        "Ps 119.0 psig of the spring's 125 psig rating (spring_overpressure)",
        "119.0 psig at the valve of its 120 psig rating (valve_overpressure)",
        "max |Xr| 53.1 mm of the 55.8 mm that trips stroke_overrun",
    ]


def test_free_stroke_is_never_near_the_stroke_overrun_it_has_not(tmp_path, capsys):
    """Issue 28 item 9: under --free-stroke no stroke_overrun trips (docs/scenarios.md), so none is near either; the
    pressure interlocks stay, and their warnings with them."""
    loaded = twin.load_scenario(GOOD, ["physics.free_stroke=true"])
    pa = loaded.scenario.rig.gas.ambient_pressure
    psi = 6894.757293168361
    assert cautions.near_interlocks(loaded, {"ps_max_pa": pa + 119 * psi, "pr_max_pa": pa, "max_abs_xr_m": 0.2}) == [
        "Ps 119.0 psig of the spring's 125 psig rating (spring_overpressure)",
        "119.0 psig at the valve of its 120 psig rating (valve_overpressure)",
    ]
    sine = str(ROOT / "scenarios" / "thesis" / "sine_1in_8.5rads_closed.toml")
    short = ["--set", "duration='3 s'", "--set", "settle_time='1 s'", "--no-record", "--no-plots"]
    code, _, err = _cli(["run", sine, "--free-stroke", "--out", str(tmp_path / "free"), *short], capsys)
    doc = json.loads((tmp_path / "free" / "metrics.json").read_text())
    assert code == 0 and doc["max_abs_xr_m"] > loaded.scenario.rig.spring.stroke + 0.005  # beyond where the overrun would trip
    assert "stroke_overrun" not in err and not any("stroke_overrun" in line for line in doc["warnings"])


@pytest.mark.parametrize(
    ("controller", "specs"),
    [
        ('type = "closed"', "closed,fixed:9V"),
        ('type = "fixed"\nvoltage = "9 V"', "closed,fixed:9V"),
        ('type = "fixed"\nvoltage = "7 V"', "closed,fixed:9V,fixed:7V"),
        ('type = "skyhook"', "closed,fixed:9V,skyhook"),
        ('type = "hybrid"\nrate = "500 Hz"', "closed,fixed:9V,hybrid:rate=500.0"),
        ('type = "external"\naddress = "tcp://127.0.0.1:5600"', "closed,fixed:9V,external:address=tcp://127.0.0.1:5600"),
        (
            'type = "python"\nclass = "laws/skyhook_plugin.py:SkyhookPlugin"\n[controller.params]\nc_sky = "1.2 kN*s/m"',
            "'closed,fixed:9V,python:{here}/laws/skyhook_plugin.py:SkyhookPlugin+c_sky=1.2 kN*s/m'",
        ),
    ],
)
def test_the_compare_command_an_amplifying_run_suggests_runs(controller, specs, tmp_path, monkeypatch):
    """Found by the docs-commands test's reading (issue 28 item 9): a closed-valve run that amplified suggested
    ``--controllers closed,fixed:9V,closed``, which compare refuses (two variants labelled 'closed'); a plugin's, a
    bare ``python``. The suggestion names the run's own controller as compare takes it, once, with its settings."""
    import re
    import shlex
    import shutil

    from twin import compare
    from twin.control.specs import split_specs

    (tmp_path / "laws").mkdir()
    shutil.copy(ROOT / "examples" / "controllers" / "skyhook_plugin.py", tmp_path / "laws")
    path = tmp_path / "case.toml"
    path.write_text(re.sub(r"\[controller\][^\[]*", f"[controller]\n{controller}\n", GOOD, count=1))
    loaded = twin.load_scenario(path)
    assert cautions.compare_specs(loaded) == specs.format(here=tmp_path.resolve())
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # compare starts a relative plugin path here: the suggestion's is absolute
    listed = split_specs(shlex.split(cautions.compare_specs(loaded))[0])
    assert [v.label for v in compare.variants(loaded, listed, False)] == listed  # each loads, none twice


def test_a_bare_number_far_from_its_default_warns_naming_the_si_unit(tmp_path, capsys):
    code, _, err = _cli(["check", _write(tmp_path, GOOD), "--set", "rig.accumulator.volume=10", "--set", "rig.carrier.mass=300"], capsys)
    assert code == 0
    assert err.splitlines() == [
        f"twin: warning: {tmp_path / 'case.toml'}: rig.accumulator.volume: the bare number 10 is read as 10 m³ (≈ 2642 gal); default "
        f"{5 * GALLON:.4g} m³ (≈ 5 gal) (528x larger); if another unit was meant, write it, e.g. '10 gal' (from --set rig.accumulator.volume=10)"
    ]
    small = twin.load_scenario(GOOD + "[rig.pipe]\ndiameter = 9e-5\n")  # a hundredth of 9.5 mm and less
    assert small.warnings == [
        "<scenario>: rig.pipe.diameter: the bare number 9e-05 is read as 9e-05 m (≈ 0.003543 in); default 0.0095 m (≈ 0.374 in) "
        "(106x smaller); if another unit was meant, write it, e.g. '9e-05 in'"
    ]
    assert twin.load_scenario(GOOD, ["rig.accumulator.volume='10 gal'"]).warnings == []  # a quantity says what it means


# --------------------------------------------------------------------------- provenance
def test_overrides_calibration_and_commit_are_recorded(tmp_path):
    twin.run_scenario(GOOD, overrides=["seed=4", "rig.carrier.mass='300 kg'"], out=tmp_path, calibration=True, record=False, plots=False)
    for name in ("metrics.json", "scenario.resolved.json"):
        doc = json.loads((tmp_path / name).read_text())
        assert doc["overrides"] == ["seed=4", "rig.carrier.mass='300 kg'"]
        prov = doc["provenance"]
        assert prov["calibration"] == "on" and prov["calibration_file"].endswith("twin/data/calibrated.toml")
        assert len(prov["calibration_sha256"]) == 64 and prov["git_commit"] == git_commit()
    off = twin.run_scenario(GOOD, calibration=False).document["provenance"]
    assert off["calibration"] == "off" and off["calibration_file"] is None and off["calibration_sha256"] is None


def test_git_commit_is_read_from_the_checkout_without_git_and_none_elsewhere(tmp_path):
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    assert git_commit(ROOT) == head
    assert git_commit(tmp_path) is None
    (tmp_path / ".git").write_text("gitdir: elsewhere\n")  # a worktree's .git file naming a missing directory
    assert git_commit(tmp_path) is None
    sha = "0123456789abcdef0123456789abcdef01234567"
    repo = tmp_path / "packed"
    (repo / ".git").mkdir(parents=True)
    (repo / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (repo / ".git" / "packed-refs").write_text(f"# pack-refs with: peeled\n{sha} refs/heads/main\n")
    assert git_commit(repo) == sha


def test_the_example_ci_workflow_runs_commands_that_parse_on_files_that_exist():
    """examples/ci/github-actions.yml: each ``run:`` (folded ``>-`` blocks joined) that calls twin parses, its globs match files."""
    import glob
    import shlex

    from twin.cli import build_parser

    lines = (ROOT / "examples/ci/github-actions.yml").read_text().splitlines()
    commands, k = [], 0
    while k < len(lines):
        text = lines[k].strip()
        if text.startswith("run:"):
            body = text.removeprefix("run:").strip()
            if body == ">-":
                indent = len(lines[k + 1]) - len(lines[k + 1].lstrip())
                parts = []
                while k + 1 < len(lines) and len(lines[k + 1]) - len(lines[k + 1].lstrip()) >= indent and lines[k + 1].strip():
                    k += 1
                    parts.append(lines[k].strip())
                body = " ".join(parts)
            if body.startswith("twin "):
                commands.append(body)
        k += 1
    assert [c.split()[1] for c in commands] == ["check", "run"]
    for command in commands:
        argv = [match for arg in shlex.split(command)[1:] for match in (sorted(glob.glob(str(ROOT / arg))) if "*" in arg else [arg])]
        assert len(argv) > 40  # the shipped scenarios, expanded
        args = build_parser().parse_args(argv)
        assert args.command in ("check", "run")
    assert "--junit" in commands[1] and "runs/ci/*/summary.png" in "\n".join(lines)
