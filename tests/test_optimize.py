"""Issue 31 item 1: ``mode = "optimize"`` (Optuna, ask-and-tell on the batch runner): objectives under constraints,
a budget, trials that fail recorded and never counted good, a study that resumes, refusals before any run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import twin.sweep as sweep
from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
BASE = str(ROOT / "scenarios" / "default.toml")
SHORT = ["duration='1.5 s'", "settle_time='0.5 s'"]
VOLUME = {"key": "rig.accumulator.volume", "min": "2 gal", "max": "10 gal", "log": True}
VOLTAGE = {"key": "controller", "values": [{"type": "closed"}, {"type": "fixed", "voltage": "6 V"}, {"type": "fixed", "voltage": "9 V"}]}


def _study(**extra) -> dict:
    return {
        "name": "opt",
        "base": BASE,
        "set": SHORT,
        "mode": "optimize",
        "trials": 6,
        "seed": 3,
        "objective": [{"metric": "rms_as_wk_m_s2", "direction": "minimize"}],
        "constraint": [{"metric": "max_abs_xr_m", "max": "1.2 in"}],
        "parameter": [VOLUME, VOLTAGE],
        **extra,
    }


def test_an_optimization_records_every_trial_marks_the_best_feasible_one_and_resumes(tmp_path):
    out = tmp_path / "opt"
    first = sweep.run(sweep.load(_study()), out, workers=2)
    rows = sweep.read(out).to_pylist()
    assert len(rows) == 6 and [r["variant"] for r in rows] == [1, 2, 3, 4, 5, 6]
    best = [r for r in rows if r["pareto"]]
    assert len(best) == 1 and best[0]["status"] == "completed" and best[0]["max_abs_xr_m"] <= 1.2 * 0.0254
    feasible = [r for r in rows if r["status"] == "completed" and r["max_abs_xr_m"] <= 1.2 * 0.0254]
    assert best[0]["rms_as_wk_m_s2"] == min(r["rms_as_wk_m_s2"] for r in feasible)
    assert all(2 - 1e-9 <= r["rig.accumulator.volume [gal]"] <= 10 + 1e-9 for r in rows)
    document = json.loads((out / "sweep.json").read_text())
    assert document["best"] == [best[0]["variant"]] and document["sampler"] == "tpe" and document["mode"] == "optimize"
    assert (out / "study.journal").stat().st_size > 0 and (out / "plots" / "history.png").stat().st_size > 20_000
    assert first.reused == 0 and first.executed == 6
    more = sweep.run(sweep.load(_study(trials=9)), out, workers=2, plots=False)  # the same study, a larger budget: 3 more
    assert more.reused == 6 and more.executed == 3 and len(sweep.read(out).to_pylist()) == 9


def test_two_objectives_give_a_feasible_front_and_failed_trials_are_recorded_not_good(tmp_path):
    spec = _study(
        objective=[{"metric": "rms_as_wk_m_s2"}, {"metric": "max_abs_xr_m"}],
        constraint=[{"metric": "bumpstop_hits", "max": 0}],
        parameter=[VOLUME, VOLTAGE, {"key": "excitation.scale", "values": [1.0, 12.0]}, {"key": "rig.carrier.mass", "values": ["230 kg", "-5 kg"]}],
        trials=8,
    )
    run = sweep.run(sweep.load(spec), tmp_path / "front", workers=2)
    rows = run.rows
    refused = [r for r in rows if r["status"] == "invalid"]
    assert refused and all("rig.carrier.mass" in r["error"] for r in refused) and not any(r["pareto"] for r in refused)
    on_stops = [r for r in rows if r["status"] == "completed" and r["bumpstop_hits"] > 0]  # x12 the road: feasible never
    assert on_stops and not any(r["pareto"] for r in on_stops)
    front = [r for r in rows if r["pareto"]]
    assert front and all(r["status"] == "completed" and r["bumpstop_hits"] == 0 for r in front)
    assert json.loads((tmp_path / "front" / "sweep.json").read_text())["front"] == [r["variant"] for r in front]
    assert (tmp_path / "front" / "plots" / "pareto.png").stat().st_size > 20_000


@pytest.mark.parametrize(
    "change, message",
    [
        ({"objective": [{"metric": "rms_as_wk"}]}, "objective: 'rms_as_wk' is not a metric of this scenario's runs (did you mean 'rms_as_wk_m_s2'?)"),
        ({"constraint": [{"metric": "max_stroke", "max": 0.03}]}, "constraint: 'max_stroke' is not a metric of this scenario's runs"),
        ({"objective": []}, "objective: missing required key; mode 'optimize' needs at least one [[objective]]"),
        ({"trials": None}, "trials: missing required key; mode 'optimize' needs a budget"),
        ({"sampler": "cmaes", "objective": [{"metric": "rms_xs_m"}, {"metric": "max_abs_xr_m"}]}, "sampler: cmaes optimizes one objective"),
        ({"constraint": [{"metric": "max_abs_xr_m", "max": "3 V"}]}, "constraint[1].max: expected a number or a quantity in a unit of m"),
        ({"mode": "grid"}, "objective: expected only in mode 'optimize', not 'grid'"),
        ({"parameter": [VOLUME, {"key": "excitation.amplitude", "values": ["1 in"]}]}, "parameter excitation.amplitude: "),
    ],
)
def test_what_an_optimization_cannot_take_is_one_line_before_any_run(tmp_path, change, message):
    table = {k: v for k, v in {**_study(), **change}.items() if v is not None}
    if change.get("mode") == "grid":
        table["parameter"] = [{"key": "seed", "values": [1]}]
    path = tmp_path / "bad.toml"
    import tomli_w

    path.write_text(tomli_w.dumps(table))
    code, _, err = _cli("sweep", str(path), "--out", str(tmp_path / "out"))
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "out" / "study.journal").exists()


def test_an_optimization_over_an_element_of_a_described_rig(tmp_path):
    """Issue 31 item 5: the keys may be a rig description's element parameters, the objective one of its metrics."""
    spec = {
        "name": "beam",
        "base": str(ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml"),
        "set": ["duration='2 s'", "settle_time='0.5 s'"],
        "mode": "optimize",
        "trials": 4,
        "seed": 1,
        "objective": [{"metric": "rms_pitch_rad"}],
        "parameter": [{"key": "rig.springs.front.volume0", "min": "0.8 L", "max": "1.6 L"}],
    }
    run = sweep.run(sweep.load(spec), tmp_path / "beam", workers=2, plots=False)
    rows = sweep.read(tmp_path / "beam").to_pylist()
    assert run.counts["completed"] == 4 and len({r["rig.springs.front.volume0"] for r in rows}) == 4
    assert all(0.8e-3 - 1e-12 <= r["rig.springs.front.volume0"] <= 1.6e-3 + 1e-12 for r in rows)
    (best,) = [r for r in rows if r["pareto"]]
    assert best["rms_pitch_rad"] == min(r["rms_pitch_rad"] for r in rows)


def test_tied_keys_take_one_value_in_a_sweep_and_in_an_optimization(tmp_path):
    """Both springs of the beam as one parameter (``tie``): every variant sets both to the same volume."""
    from twin.api import load_scenario

    base = str(ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml")
    tied = {"key": "rig.springs.front.volume0", "tie": ["rig.springs.rear.volume0"]}
    grid = sweep.load({"base": base, "parameter": [{**tied, "values": ["0.9 L", "1.4 L"]}]})
    for variant in sweep.generate(grid):
        springs = load_scenario(base, variant.overrides).rig_description.description.springs
        assert springs["front"].volume0 == springs["rear"].volume0 == pytest.approx(float(variant.values[tied["key"]].split()[0]) * 1e-3)
    study = {"name": "tied", "base": base, "set": ["duration='1 s'", "settle_time='0.2 s'"], "mode": "optimize", "trials": 2,
             "objective": [{"metric": "rms_pitch_rad"}], "parameter": [{**tied, "min": "0.8 L", "max": "1.6 L"}]}  # fmt: skip
    run = sweep.run(sweep.load(study), tmp_path / "tied", workers=1, plots=False)
    assert all("rig.springs.rear.volume0=" in row["command"] for row in run.rows)
    with pytest.raises(sweep.SweepError, match="'rig.springs.rear.volume0' is swept twice"):
        sweep.load({"base": base, "parameter": [{**tied, "values": ["1 L"]}, {"key": "rig.springs.rear.volume0", "values": ["1 L"]}]})


def test_an_optimization_runs_its_trials_on_a_dask_cluster_as_locally(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = sweep.load(_study(trials=4))
    local = sweep.run(spec, tmp_path / "local", workers=2, plots=False)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        on_dask = sweep.run(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, plots=False)
    assert on_dask.backend == "dask" and on_dask.executed == 4
    keys = ("variant", "status", "rms_as_wk_m_s2", "rig.accumulator.volume")
    assert [[r[k] for k in keys] for r in on_dask.rows] == [[r[k] for k in keys] for r in local.rows]  # the same seeded search, the same runs
