"""Sweep plots that tell the truth: variants on the stops or stopped are marked and off the fronts, stroke axes show
the stops, labels in words and units, timing panels on request, constant panels scaled, the best-variants table."""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from twin import sweep
from twin.cli import main
from twin.scenario.metric_names import METRIC_NAMES, TIMING_METRICS
from twin.sweep import best, plots, table
from twin.sweep.labels import metric_label, parameter_label
from twin.util.units import GALLON, PSI

STOPS_MM = 50.8
# 1 s of a closed-valve sine near resonance: 0.1 and 0.3 in stay clear, 1 in hits the stops, and a 70 psi spring rating stops it
BASE = (
    'name = "stops"\nduration = "1 s"\nsettle_time = "0.3 s"\nseed = 1\n'
    '[excitation]\ntype = "sine"\namplitude = "0.3 in"\nfrequency = "11 rad/s"\nramp_time = "0.1 s"\n'
    '[controller]\ntype = "closed"\n'
)
SWEEP = """name = "stops"
base = "base.toml"
[[parameter]]
key = "excitation.amplitude"
values = ["0.1 in", "0.3 in", "1 in"]
[[parameter]]
key = "rig.spring.max_pressure_gauge"
values = ["70 psi", "125 psi"]
"""


@pytest.fixture(scope="module")
def stopped_sweep(tmp_path_factory) -> tuple[int, str, Path]:
    folder = tmp_path_factory.mktemp("stops")
    (folder / "base.toml").write_text(BASE)
    (folder / "sweep.toml").write_text(SWEEP)
    printed = io.StringIO()
    with redirect_stdout(printed):
        code = main(["sweep", str(folder / "sweep.toml"), "--out", str(folder / "out"), "--workers", "2", "--progress", "off"])
    return code, printed.getvalue(), folder / "out"


def _by_label(rows: list[dict]) -> dict[str, dict]:
    return {r["label"]: r for r in rows}


def test_variants_on_the_stops_or_stopped_are_off_the_isolation_front(stopped_sweep):
    code, _, out = stopped_sweep
    assert code == 0
    rows = table.read(out).to_pylist()
    by = _by_label(rows)
    hit = by["excitation.amplitude=1 in, rig.spring.max_pressure_gauge=125 psi"]
    assert hit["status"] == "completed" and hit["bumpstop_hits"] > 0 and hit["max_abs_xr_m"] * 1e3 > STOPS_MM
    stopped = [r for r in rows if r["status"] == "interlock"]
    assert [r["label"] for r in stopped] == ["excitation.amplitude=1 in, rig.spring.max_pressure_gauge=70 psi"]
    assert all(r["pareto"] is None for r in stopped)
    ok = [r for r in rows if r["status"] == "completed"]
    # the hit variant isolates better than the clear ones: on the plain front it would be "best"
    plain = sweep.pareto_front([(r["max_abs_xr_m"], r["isolation_ratio"]) for r in ok])
    assert plain[ok.index(hit)] and hit["isolation_ratio"] < min(r["isolation_ratio"] for r in ok if r["bumpstop_hits"] == 0)
    assert hit["pareto"] is False
    front = [r["label"] for r in rows if r["pareto"]]
    assert front and all(r.startswith("excitation.amplitude=0.1 in") for r in front)
    assert {r["label"] for r in plots.isolation_front(rows)} == set(front)
    assert {r["label"] for r in plots.comfort_front(rows)} <= {r["label"] for r in ok if r["bumpstop_hits"] == 0}


def test_every_plot_of_a_sweep_with_stopped_variants(stopped_sweep):
    _, printed, out = stopped_sweep
    names = sorted(p.name for p in (out / "plots").iterdir())
    assert names == [
        "comfort_vs_stroke.png",
        "heatmap.png",
        "metrics_vs_excitation.amplitude.png",
        "metrics_vs_rig.spring.max_pressure_gauge.png",
        "pareto.png",
    ]
    assert all((out / "plots" / n).stat().st_size > 30_000 for n in names)
    assert "plots not written" not in printed


def test_the_console_ends_with_the_best_variants_clear_of_the_stops(stopped_sweep):
    _, printed, out = stopped_sweep
    rows = table.read(out).to_pylist()
    clear = [r for r in rows if r["status"] == "completed" and r["bumpstop_hits"] == 0]
    assert len(clear) == 4
    assert "best variants (of 4 completed clear of the stops; 2 excluded: 1 hit the bump stops, 1 interlock):" in printed
    lines = {line.split("  ")[1].strip(): line for line in printed.splitlines() if line.startswith("  ") and "  " in line[2:]}
    for name, metric, scale in (("isolation ratio", "isolation_ratio", 1.0), ("RMS Xs", "rms_xs_m", 1e3), ("peak stroke", "max_abs_xr_m", 1e3)):
        winner = min(clear, key=lambda r: r[metric])
        line = next(text for key, text in lines.items() if key == name)
        assert f" {winner['variant']} " in line and f"{winner[metric] * scale:.4g}" in line and winner["label"] in line
    assert "Wk-weighted RMS" in printed


def test_labels_are_words_and_units():
    assert parameter_label("rig.accumulator.volume").text == "accumulator volume [gal]"
    assert parameter_label("rig.accumulator.volume").per_si * 5 * GALLON == pytest.approx(5.0)
    assert parameter_label("rig.spring.max_pressure_gauge", ("psi", 1 / PSI)).text == "spring pressure limit [psi]"
    assert parameter_label("controller.voltage").text == "valve voltage [V]"
    # the fallback: the name in words, the SI unit of twin.rig.params in the usual display unit
    assert parameter_label("rig.valve.crack_voltage").text == "valve crack voltage [V]"
    gas = parameter_label("rig.gas.ambient_pressure")
    assert gas.text == "gas ambient pressure [kPa abs]" and gas.per_si == 1e-3
    assert parameter_label("rig.spring.nominal_height").text == "spring nominal height [mm]"
    assert metric_label("rms_xs_m").text == "RMS Xs (carrier) [mm]" and metric_label("ps_max_pa").text == "Ps max [kPa abs]"
    axis = plots._Axis("rig.accumulator.volume", [{"rig.accumulator.volume": 5 * GALLON}], {})
    assert axis.label == "accumulator volume [gal]" and axis.text(5 * GALLON) == "5"
    assert all("." not in metric_label(m).words or "ISO" in metric_label(m).words for m in METRIC_NAMES)


def _rows(**metrics: float) -> list[dict]:
    rows = []
    for k, volts in enumerate((5.0, 6.0, 7.0)):
        row = {"status": "completed", "controller.voltage": volts, "label": f"v{k}", "variant": k + 1}
        row.update({m: 0.01 * (1 + k) for m in METRIC_NAMES if m not in TIMING_METRICS})  # no external controller
        row.update(bumpstop_hits=0, max_abs_xr_m=0.020 + 0.01 * k, rms_xd_m=0.0178 + k * 1e-18, valve_voltage_mean_v=volts, wall_time_s=1.0 + k)
        row.update(metrics)
        rows.append(row)
    return rows


def _figure_of(monkeypatch, draw) -> object:
    figures: list = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    draw()
    (fig,) = figures
    return fig


def test_a_metric_the_same_in_every_variant_gets_no_panel_and_is_listed(monkeypatch, tmp_path):
    assert plots.constant_limits([0.5, 0.5 + 1e-16]) == pytest.approx((0.475, 0.525))
    assert plots.constant_limits([0.0, 0.0]) == (-1.0, 1.0)
    assert plots.constant_limits([1.0, 2.0]) is None
    assert plots.is_constant([0.0, 0.0]) and plots.is_constant([0.5578, 0.5578 + 0.5e-4])  # a shaker's micrometre of noise
    assert not plots.is_constant([1.0, 1.002]) and not plots.is_constant([0.0, 1.0]) and not plots.is_constant([3.0])
    fig = _figure_of(monkeypatch, lambda: plots.metrics_vs(tmp_path, "controller.voltage", ["controller.voltage"], _rows(), {}, stroke_m=0.0508))
    titles = [a.get_title() for a in fig.axes if a.get_title()]
    assert not any(t.startswith(("RMS Xd", "bump-stop hits")) for t in titles) and any(t.startswith("mean valve voltage") for t in titles)
    assert "the same in every variant: RMS Xd (base) 17.8 mm; bump-stop hits 0" in fig._suptitle.get_text()


def test_stroke_panels_show_the_stops_and_timing_waits_to_be_asked(monkeypatch, tmp_path):
    rows = _rows()
    fig = _figure_of(monkeypatch, lambda: plots.metrics_vs(tmp_path, "controller.voltage", ["controller.voltage"], rows, {}, stroke_m=0.0508))
    titles = [a.get_title() for a in fig.axes if a.get_title()]
    assert not any(t.startswith(("wall time", "real-time factor", "simulated time", "latency")) for t in titles)
    assert len(plots.plotted_metrics(rows)) == len(METRIC_NAMES) - len(plots.RUN_TIMING) - len(TIMING_METRICS)
    assert len(titles) == len(plots.plotted_metrics(rows)) - 2  # RMS Xd and the bump-stop hits: the same in every variant
    stroke = next(a for a in fig.axes if a.get_title().startswith("peak stroke"))
    assert any(list(line.get_ydata()) == [STOPS_MM, STOPS_MM] for line in stroke.get_lines())
    assert "wall_time_s" in plots.plotted_metrics(rows, timing=True) and "latency_p50_s" not in plots.plotted_metrics(rows, timing=True)
    assert "latency_p50_s" in plots.plotted_metrics([{**rows[0], "latency_p50_s": 0.001}], timing=True)


def test_the_front_plots_mark_the_stopped_and_the_hit_variants(monkeypatch, tmp_path):
    rows = _rows(isolation_ratio=0.9)
    rows[0].update(isolation_ratio=0.5, bumpstop_hits=3, max_abs_xr_m=0.0512)
    rows[1].update(status="interlock", isolation_ratio=0.4)
    fig = _figure_of(monkeypatch, lambda: plots.pareto(tmp_path, ["controller.voltage"], rows, {}, stroke_m=0.0508))
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "hit the bump stops (1; not on the front)" in labels
    assert any(lab.startswith("stopped: interlock, diverged (1;") for lab in labels)
    assert "Pareto front (1, clear of the stops)" in labels and "bump stops 50.8 mm (2 in)" in labels
    assert [r["variant"] for r in plots.isolation_front(rows)] == [3]


def test_the_best_table_without_a_clear_variant_is_empty():
    rows = _rows(bumpstop_hits=2)
    assert best.table(rows) == "" and best.best(rows, "isolation_ratio") is None
    assert best.excluded(rows) == {"hit the bump stops": 3}
    text = best.table(_rows())
    assert text.startswith("  best variants (of 3 completed clear of the stops):") and "excluded" not in text


def test_plot_timing_in_the_sweep_file(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "a.toml").write_text("plot_timing = true\n" + SWEEP)
    assert sweep.load(tmp_path / "a.toml").plot_timing is True
    (tmp_path / "c.toml").write_text(SWEEP)
    assert sweep.load(tmp_path / "c.toml").plot_timing is False
    (tmp_path / "b.toml").write_text('plot_timing = "yes"\n' + SWEEP)
    assert main(["sweep", str(tmp_path / "b.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "plot_timing" in err and "expected true or false" in err and len(err.strip().splitlines()) == 1
