"""What-if sweeps: variants, failure isolation, resume, local pool = Dask, the example sweeps, the CLI."""

from __future__ import annotations

import json
import math
import os
import signal
import typing
from pathlib import Path
from types import SimpleNamespace

import pytest

from tests.conftest import short_sine
from twin import sweep
from twin.cli import main
from twin.scenario import ScenarioError, apply_overrides, load, parse_override
from twin.scenario.metric_names import METRIC_NAMES
from twin.sweep import plots, table
from twin.sweep.variants import toml_value
from twin.sweep.worker import run_variant

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "scenarios" / "sweeps").glob("*.toml"))

# a short, fast base: 0.5 s of a 0.3 in sine at 11 rad/s, valve held at 6.5 V
BASE = short_sine('type = "fixed"\nvoltage = "6.5 V"')

# columns that may differ between two runs of the same variant (timing, where it ran)
VOLATILE = {"wall_time_s", "realtime_factor", "elapsed_s", "worker", "cached", "attempts"}


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _sweep(folder: Path, body: str, name: str = "sweep.toml") -> Path:
    _write(folder, "base.toml", BASE)
    return _write(folder, name, 'base = "base.toml"\n' + body)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _comparable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _assert_same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(_comparable(a), _comparable(b)):
        diff = {k: (ra[k], rb.get(k)) for k in ra if not _same(ra[k], rb.get(k))}
        assert not diff, f"variant {ra['variant']} differs: {diff}"


# --------------------------------------------------------------------------- task functions the tests inject
# (top-level, so the local workers can import them: python -m twin.batch.serve tests.test_sweep:<name>)
def raising_task(task: dict) -> dict:
    """run_variant, but the simulation raises inside the run for seed 13."""
    if task["loaded"].scenario.seed != 13:
        return run_variant(task)
    import twin.run.simulation

    original = twin.run.simulation.Simulation.run

    def broken(self, progress=None, sink=None):
        return 1 / 0

    twin.run.simulation.Simulation.run = broken
    try:
        return run_variant(task)
    finally:
        twin.run.simulation.Simulation.run = original


def dying_task(task: dict) -> dict:
    """Seed 2: the worker dies on its first attempt only. Seed 3: killed on every attempt."""
    seed = task["loaded"].scenario.seed
    marker = Path(os.environ["TWIN_TEST_MARKERS"]) / f"seed{seed}"
    if seed == 2 and not marker.exists():
        marker.write_text("died once")
        os._exit(3)
    if seed == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_variant(task)


# --------------------------------------------------------------------------- sweep files and variants
def test_grid_uses_every_combination_with_units_as_written(tmp_path):
    spec = sweep.load(
        _sweep(
            tmp_path,
            """
[[parameter]]
key = "rig.accumulator.volume"
values = ["1 gal", "20 gal"]
[[parameter]]
key = "controller.voltage"
min = "5 V"
max = "8 V"
num = 4
""",
        )
    )
    variants = sweep.generate(spec)
    assert len(variants) == 8
    assert variants[0].overrides == ['rig.accumulator.volume="1 gal"', 'controller.voltage="5 V"']
    assert [v.values["controller.voltage"] for v in variants[:4]] == ["5 V", "6 V", "7 V", "8 V"]
    loaded = load(spec.base, variants[-1].overrides)
    assert loaded.scenario.rig.accumulator.volume == pytest.approx(20 * 3.785411784e-3)
    assert loaded.scenario.controller.voltage == 8.0


def test_zip_random_and_latin_hypercube(tmp_path):
    zipped = sweep.load(
        _sweep(
            tmp_path,
            """
mode = "zip"
[[parameter]]
key = "rig.carrier.mass"
values = [150, 250, 350]
[[parameter]]
key = "rig.pipe.diameter"
min = "0.25 in"
max = "1 in"
num = 3
""",
        )
    )
    assert [v.values for v in sweep.generate(zipped)] == [
        {"rig.carrier.mass": 150, "rig.pipe.diameter": "0.25 in"},
        {"rig.carrier.mass": 250, "rig.pipe.diameter": "0.625 in"},
        {"rig.carrier.mass": 350, "rig.pipe.diameter": "1 in"},
    ]
    body = """
samples = 10
seed = 4
[[parameter]]
key = "rig.valve.bandwidth"
min = "1 Hz"
max = "40 Hz"
log = true
[[parameter]]
key = "seed"
min = 1
max = 5
"""
    for mode in ("random", "lhs"):
        spec = sweep.load(_sweep(tmp_path, f'mode = "{mode}"\n' + body, f"{mode}.toml"))
        a, b = sweep.generate(spec), sweep.generate(spec)
        assert [v.overrides for v in a] == [v.overrides for v in b], "seeded: the same points every time"
        bandwidths = [float(v.values["rig.valve.bandwidth"].split()[0]) for v in a]
        assert all(1 <= f <= 40 for f in bandwidths)
        assert all(isinstance(v.values["seed"], int) and 1 <= v.values["seed"] <= 5 for v in a)
    lhs = sweep.generate(sweep.load(tmp_path / "lhs.toml"))
    # Latin hypercube: one sample in each of the 10 equal strata of log(bandwidth)
    strata = sorted(int(10 * math.log(float(v.values["rig.valve.bandwidth"].split()[0])) / math.log(40)) for v in lhs)
    assert strata == list(range(10))


def test_controllers_multiply_the_points(tmp_path):
    spec = sweep.load(
        _sweep(
            tmp_path,
            """
controllers = [{type = "closed"}, {type = "fixed", voltage = "7 V"}]
[[parameter]]
key = "rig.carrier.mass"
values = [200, 300]
""",
        )
    )
    variants = sweep.generate(spec)
    assert [v.controller for v in variants] == ["closed", "closed", "fixed voltage=7 V", "fixed voltage=7 V"]
    assert load(spec.base, variants[0].overrides).scenario.controller.type == "closed"
    assert load(spec.base, variants[3].overrides).scenario.controller.voltage == 7.0


@pytest.mark.parametrize("value", [1, -2.5, 1e-9, True, "5 gal", 'it\'s "quoted"', [1, "a"], {"type": "fixed", "voltage": "6 V"}])
def test_override_values_read_back_unchanged(value):
    _, parsed = parse_override(f"a.b={toml_value(value)}")
    assert parsed == value


BAD_SWEEPS = {
    "unknown key": ('[[parameter]]\nkey = "seed"\nvalues = [1]\n[[paramter]]\n', ["paramter", "unknown key", "parameter"]),
    "no parameters": ("", ["parameter", "at least one"]),
    "range without num": ('[[parameter]]\nkey = "seed"\nmin = 1\nmax = 3\n', ["parameter[1].num", "grid"]),
    "values and range": ('[[parameter]]\nkey = "seed"\nvalues = [1]\nmin = 1\nmax = 2\n', ["parameter[1]", "not both"]),
    "max below min": ('[[parameter]]\nkey = "rig.carrier.mass"\nmin = "300 kg"\nmax = "200 kg"\nnum = 3\n', ["parameter[1].max", "min"]),
    "units that do not convert": ('[[parameter]]\nkey = "rig.carrier.mass"\nmin = "200 kg"\nmax = "3 m"\nnum = 3\n', ["parameter[1].max", "kg"]),
    "zip of unequal lengths": (
        'mode = "zip"\n[[parameter]]\nkey = "seed"\nvalues = [1, 2]\n[[parameter]]\nkey = "rig.carrier.mass"\nvalues = [200]\n',
        ["zip", "seed: 2"],
    ),
    "samples in grid mode": ('samples = 3\n[[parameter]]\nkey = "seed"\nvalues = [1]\n', ["samples", "random"]),
    "unknown mode": ('mode = "bayes"\n[[parameter]]\nkey = "seed"\nvalues = [1]\n', ["mode", "'lhs'"]),
    "swept twice": ('[[parameter]]\nkey = "seed"\nvalues = [1]\n[[parameter]]\nkey = "seed"\nvalues = [2]\n', ["parameter[2].key", "twice"]),
    "every variant invalid": (
        '[[parameter]]\nkey = "rig.acumulator.volume"\nvalues = ["5 gal"]\n',
        ["every variant is invalid", "rig.acumulator", "unknown key"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_SWEEPS), ids=list(BAD_SWEEPS))
def test_bad_sweep_file_is_one_line_exit_2(case, tmp_path, capsys):
    body, needles = BAD_SWEEPS[case]
    path = _sweep(tmp_path, body)
    code = main(["sweep", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twin: error: ") and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"
    assert not (tmp_path / "out" / "results.parquet").exists()


def test_missing_base_scenario(tmp_path, capsys):
    path = _write(tmp_path, "s.toml", 'base = "nope.toml"\n[[parameter]]\nkey = "seed"\nvalues = [1]\n')
    assert main(["sweep", str(path)]) == 2
    err = capsys.readouterr().err
    assert "base" in err and "nope.toml" in err and "not found" in err


# --------------------------------------------------------------------------- running: isolation, resume, Dask
SIX = """
name = "six"
[[parameter]]
key = "rig.carrier.mass"
values = ["150 kg", "200 kg", "229.6 kg", "300 kg", "350 kg", "5000 kg"]   # 5000 kg: ~1200 psi, over the 125 psi rating
"""


def test_six_variants_one_bad_then_resume_then_dask(tmp_path):
    spec = sweep.load(_sweep(tmp_path, SIX))
    first = sweep.run(spec, tmp_path / "out", workers=2, plots=False)
    rows = table.read(tmp_path / "out").to_pylist()
    assert [r["status"] for r in rows] == ["completed"] * 5 + ["interlock"]
    bad = rows[-1]
    assert "spring_overpressure" in bad["error"] and "125 psi" in bad["error"]
    assert all(r["error"] == "" for r in rows[:5])
    assert all(r["rms_xs_m"] > 0 and r["isolation_ratio"] > 0 for r in rows[:5])
    assert first.executed == 6 and first.reused == 0
    assert [r["rig.carrier.mass"] for r in rows] == pytest.approx([150, 200, 229.6, 300, 350, 5000])
    assert (tmp_path / "out" / "results.csv").read_text().count("\n") == 7

    again = sweep.run(spec, tmp_path / "out", workers=2, plots=False)
    assert again.executed == 0 and again.reused == 6, "a second run executes nothing new"
    rerows = table.read(tmp_path / "out").to_pylist()
    assert all(r["cached"] for r in rerows)
    _assert_same_rows(rows, rerows)

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        on_dask = sweep.run(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, plots=False)
    assert on_dask.executed == 6 and on_dask.backend == "dask"
    _assert_same_rows(rows, table.read(tmp_path / "dask").to_pylist())


def test_reuse_warns_about_other_source_and_fresh_runs_everything_again(tmp_path):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [1, 2]\n'))
    sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert not sweep.run(spec, tmp_path / "out", workers=1, plots=False).warnings
    for entry in (tmp_path / "out" / "cache").glob("*.json"):  # as if made by an older working copy
        entry.write_text(json.dumps({**json.loads(entry.read_text()), "source": "0123456789abcdef"}))
    reused = sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert reused.executed == 0 and any("other source code" in w and "--fresh" in w for w in reused.warnings)
    assert sweep.run(spec, tmp_path / "out", workers=1, plots=False, fresh=True).executed == 2


def test_a_variant_that_raises_is_a_row_with_its_error(tmp_path):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [11, 12, 13]\n'))
    run = sweep.run(spec, tmp_path / "out", workers=2, plots=False, task_fn=raising_task)
    by_seed = {r["seed"]: r for r in run.rows}
    assert by_seed[11]["status"] == by_seed[12]["status"] == "completed"
    assert by_seed[13]["status"] == "error"
    assert "ZeroDivisionError" in by_seed[13]["error"] and "test_sweep.py" in by_seed[13]["error"]


@pytest.mark.slow
def test_a_dead_worker_costs_only_its_variant(tmp_path, monkeypatch):
    monkeypatch.setenv("TWIN_TEST_MARKERS", str(tmp_path))
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [1, 2, 3, 4]\n'))
    run = sweep.run(spec, tmp_path / "out", workers=2, plots=False, task_fn=dying_task)
    by_seed = {r["seed"]: r for r in run.rows}
    assert by_seed[1]["status"] == by_seed[4]["status"] == "completed"
    assert by_seed[2]["status"] == "completed" and by_seed[2]["attempts"] == 2, "died once, retried, finished"
    assert by_seed[3]["status"] == "crashed"
    assert "SIGKILL" in by_seed[3]["error"] and "2 attempts" in by_seed[3]["error"]
    # a crash is not cached (the next run tries it again); the others are
    cache = sweep.runner.Cache(tmp_path / "out" / "cache")
    assert cache.get(by_seed[3]["key"]) is None and cache.get(by_seed[2]["key"]) is not None


def _unimportable_task(task: dict) -> dict:
    return run_variant(task)


_unimportable_task.__module__ = "twin_no_such_module"


def test_workers_that_cannot_start_stop_the_sweep_with_one_error(tmp_path):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [1, 2]\n'))
    with pytest.raises(sweep.SweepError, match="workers cannot start"):
        sweep.run(spec, tmp_path / "out", workers=1, plots=False, task_fn=_unimportable_task)


def test_an_invalid_variant_is_a_row_and_never_runs(tmp_path):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "controller.voltage"\nvalues = ["6 V", "12 V"]\n'))
    run = sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert [r["status"] for r in run.rows] == ["completed", "invalid"]
    assert "controller.voltage" in run.rows[1]["error"] and "<= 10" in run.rows[1]["error"]
    assert "--set controller.voltage=" in run.rows[1]["error"]
    assert run.executed == 1


def test_an_interrupted_sweep_keeps_what_finished_and_resumes(tmp_path, monkeypatch):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [1, 2, 3]\n'))
    real_put = sweep.runner.Cache.put
    calls = []

    def put_then_interrupt(self, key, row):
        calls.append(key)
        stored = real_put(self, key, row)
        if len(calls) == 1:
            raise KeyboardInterrupt
        return stored

    monkeypatch.setattr(sweep.runner.Cache, "put", put_then_interrupt)
    run = sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert run.interrupted
    statuses = [r["status"] for r in table.read(tmp_path / "out").to_pylist()]
    assert statuses.count("pending") == 2 and len(statuses) == 3
    monkeypatch.setattr(sweep.runner.Cache, "put", real_put)
    resumed = sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert resumed.reused == 1 and resumed.executed == 2
    assert [r["status"] for r in resumed.rows] == ["completed"] * 3


@pytest.mark.slow
def test_record_writes_each_variants_run_folder(tmp_path):
    spec = sweep.load(_sweep(tmp_path, '[[parameter]]\nkey = "seed"\nvalues = [1, 2]\n'))
    run = sweep.run(spec, tmp_path / "out", workers=2, plots=False, record=True)
    for row in run.rows:
        folder = tmp_path / "out" / row["run_folder"]
        assert (folder / "metrics.json").is_file() and (folder / "timeseries.npz").is_file()
        assert "--set seed=" in (folder / "scenario.toml").read_text()
    assert sweep.run(spec, tmp_path / "out", workers=2, plots=False, record=True).executed == 0


@pytest.mark.slow
def test_cli_sweep_writes_table_and_plots(tmp_path, capsys):
    path = _sweep(
        tmp_path,
        """
name = "cli"
[[parameter]]
key = "rig.accumulator.volume"
values = ["1 gal", "5 gal"]
[[parameter]]
key = "controller.voltage"
values = ["5 V", "8 V"]
""",
    )
    argv = ["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "2", "--progress", "off", "--set", "duration='0.4 s'"]
    code = main(argv)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "4 variants: 4 completed" in out
    for name in (
        "results.parquet",
        "results.csv",
        "sweep.json",
        "plots/heatmap.png",
        "plots/pareto.png",
        "plots/comfort_vs_stroke.png",
        "plots/metrics_vs_rig.accumulator.volume.png",
        "plots/metrics_vs_controller.voltage.png",
    ):
        assert (tmp_path / "out" / name).is_file(), name
    rows = table.read(tmp_path / "out").to_pylist()
    assert all(r["sim_time_s"] == pytest.approx(0.4) for r in rows), "--set applies to every variant"
    assert sum(bool(r["pareto"]) for r in rows) >= 1
    assert all(r["command"].startswith("twin run ") and "duration=" in r["command"] for r in rows)


def test_pareto_front():
    points = [(1, 5), (2, 3), (3, 4), (4, 1), (2, 3), (5, 5)]
    assert sweep.pareto_front(points) == [True, True, False, True, True, False]


# --------------------------------------------------------------------------- plots of rows that lack values
PLOT_DIMS = ["controller.voltage", "excitation.scale"]
PLOT_UNITS = {"controller.voltage": ("V", 1.0)}


def _plot_row(status: str, volts: float | None, scale: float | None, **metrics: float | None) -> dict:
    """A table row as the runner leaves it: an invalid one has no parameter values, a failed one no metrics."""
    row: dict = {"status": status, "controller.voltage": volts, "excitation.scale": scale, "pareto": None}
    if status in ("completed", "interlock", "diverged"):
        row.update({m: 0.001 * (1 + volts + scale) for m in METRIC_NAMES}, isolation_ratio=0.5 + scale, bumpstop_hits=0)
        row.update(metrics)
        row["pareto"] = status == "completed"
    return row


def _plot(tmp_path: Path, rows: list[dict], mode: str = "zip", dims: list[str] | None = None) -> tuple[list[str], list[str]]:
    lines: list[str] = []
    spec = SimpleNamespace(mode=mode, name="plots")
    paths = plots.plot_all(tmp_path / "plots", spec, dims or PLOT_DIMS, rows, PLOT_UNITS, stroke_m=0.0508, log=lines.append)
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in paths)
    assert not list((tmp_path / "plots").glob("*.part.png")) if paths else True
    return sorted(p.name for p in paths), lines


def test_plots_leave_out_variants_without_values_and_say_so(tmp_path):
    rows = [
        _plot_row("completed", 6.0, 0.3),
        _plot_row("invalid", None, None),  # e.g. 50 V: refused before running, no resolved parameters
        _plot_row("completed", 7.0, 0.7),
        _plot_row("error", 7.5, 0.8),
        _plot_row("crashed", 8.0, 0.9),
        _plot_row("pending", 8.5, 1.0),
        _plot_row("interlock", 9.0, 1.1, isolation_ratio=math.nan, rms_xs_m=None),  # stopped before its settle time
        _plot_row("completed", 9.5, 1.2, isolation_ratio=math.nan),  # a completed run with a NaN metric
    ]
    names, lines = _plot(tmp_path, rows)
    assert names == ["comfort_vs_stroke.png", "metrics_vs_controller.voltage.png", "metrics_vs_excitation.scale.png", "pareto.png"]
    assert len(lines) == 1, lines
    assert "4 of 8 variants not shown" in lines[0] and "1 crashed, 1 error, 1 invalid, 1 pending" in lines[0]


def test_plots_of_a_grid_with_an_invalid_column_keep_the_heat_map(tmp_path):
    rows = [_plot_row("invalid", None, None) if v == 50.0 else _plot_row("completed", v, s) for s in (0.3, 0.5) for v in (6.0, 50.0, 7.0)]
    rows[0] = _plot_row("interlock", 6.0, 0.3, isolation_ratio=math.nan)
    names, lines = _plot(tmp_path, rows, mode="grid")
    assert "heatmap.png" in names and len(names) == 5
    assert lines == ["plots: 2 of 6 variants not shown, having no metrics (2 invalid; see results.csv)"]


def test_plots_of_string_values_a_single_variant_and_none(tmp_path):
    labels = [_plot_row("completed", 6.0, 0.3) | {"controller": name} for name in ("closed", "fixed voltage=6.5 V", "skyhook")]
    labels[1] = _plot_row("error", 6.0, 0.3) | {"controller": "fixed voltage=6.5 V"}
    names, lines = _plot(tmp_path / "labels", labels, mode="grid", dims=["controller"])
    assert names == ["comfort_vs_stroke.png", "metrics_vs_controller.png", "pareto.png"] and "1 error" in lines[0]

    names, lines = _plot(tmp_path / "single", [_plot_row("completed", 6.0, 0.3), _plot_row("invalid", None, None)])
    assert (
        names == ["comfort_vs_stroke.png", "metrics_vs_controller.voltage.png", "metrics_vs_excitation.scale.png", "pareto.png"] and len(lines) == 1
    )

    failed = [_plot_row("error", 6.0, 0.3), _plot_row("invalid", None, None), _plot_row("pending", 7.0, 0.5)]
    names, lines = _plot(tmp_path / "none", failed)
    assert names == [] and not (tmp_path / "none" / "plots").exists()
    assert lines == ["plots: none written, no variant has metrics to plot (1 error, 1 invalid, 1 pending)"]


def test_cli_zip_sweep_with_an_invalid_variant_keeps_its_plots(tmp_path, capsys):
    path = _sweep(
        tmp_path,
        """
name = "zip"
mode = "zip"
[[parameter]]
key = "controller.voltage"
values = ["6 V", "50 V", "7 V"]
[[parameter]]
key = "excitation.amplitude"
values = ["0.2 in", "0.3 in", "0.4 in"]
""",
    )
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--progress", "off", "--set", "duration='0.3 s'"])
    captured = capsys.readouterr()
    assert code == 1, captured.out  # an invalid variant is a failed one
    assert "plots not written" not in captured.err and "Traceback" not in captured.err
    assert "plots: 1 of 3 variants not shown, having no metrics (1 invalid; see results.csv)" in captured.out
    written = sorted(p.name for p in (tmp_path / "out" / "plots").iterdir())
    assert written == ["comfort_vs_stroke.png", "metrics_vs_controller.voltage.png", "metrics_vs_excitation.amplitude.png", "pareto.png"]


# --------------------------------------------------------------------------- the example sweeps
def _registered_controllers() -> set[str]:
    from twin.control import ControllerConfig

    union = typing.get_args(ControllerConfig)[0]
    members = typing.get_args(union) or (union,)
    return {typing.get_args(m.model_fields["type"].annotation)[0] for m in members}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_sweeps_are_valid(path):
    spec = sweep.load(path)
    variants = sweep.generate(spec)
    assert variants
    base = load(spec.base).raw
    wanted = {apply_overrides(base, v.overrides).get("controller", {}).get("type", "closed") for v in variants}
    missing = wanted - _registered_controllers()
    if missing:
        pytest.skip(f"controller type(s) {sorted(missing)} not registered yet")
    for v in variants:
        try:
            load(spec.base, v.overrides)
        except ScenarioError as err:
            pytest.fail(f"{path.name} variant {v.index} ({v.label}): {err}")


def test_the_carrier_mass_sweep_keeps_the_ride_height():
    spec = sweep.load(ROOT / "scenarios" / "sweeps" / "carrier_mass.toml")
    for v in sweep.generate(spec):
        rig = load(spec.base, v.overrides).scenario.rig
        assert rig.operating.spring_pressure is None
        assert rig.equilibrium_pressure() == pytest.approx(rig.gas.ambient_pressure + rig.carrier.mass * 9.80665 / rig.spring.aeff0)


def test_a_variant_the_run_refuses_before_stepping_is_invalid_not_an_error(tmp_path):
    """Issue 30 item 6: a sine beyond the shaker's stroke is refused as twin check refuses it: the row says invalid."""
    path = _sweep(tmp_path, '[[parameter]]\nkey = "excitation.amplitude"\nvalues = ["0.3 in", "5 in"]\n')
    result = sweep.run(sweep.load(path), tmp_path / "out", workers=1)
    by_amplitude = {round(r["excitation.amplitude"], 6): r for r in result.rows}
    assert by_amplitude[round(0.3 * 0.0254, 6)]["status"] == "completed"
    refused = by_amplitude[round(5 * 0.0254, 6)]
    assert refused["status"] == "invalid" and "excitation" in refused["error"] and "stroke" in refused["error"], refused
