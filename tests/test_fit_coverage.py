"""Issue 27 item 2: the fit's 95 % intervals checked as a statistician would, by their coverage over many noisy records.

Twenty seeds, each a pair of synthetic records (a 3 s swept sine at 6.5 V and a 3 s step at 7 V) of the perturbed rig
(:data:`twin.measured.synth.PERTURBATION`), with sensor noise on every channel, the driving base motion's too
(:data:`twin.measured.synth.SENSORS`: 13 um on Xd, 0.25 mm on Xs, 0.86 kPa on Ps), anti-aliased and resampled as a
logger would. Each pair is fitted for the three perturbed parameters from the calibrated start values; the interval
estimate -+ 1.96 standard errors must hold the truth in at least 90 % of the 60 cases, and the estimates must not
sit on one side of the truth (a bias the intervals do not cover). The coverage is printed (``pytest -s``).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.test_fit import step, sweep
from twin.batch import map_items
from twin.measured import load_map
from twin.measured.fit import Z95, fit
from twin.measured.synth import PERTURBATION, make_records

SEEDS = range(1, 21)
KEYS = tuple(PERTURBATION)


def one_seed(seed: int) -> dict:
    """The fit of one seed's records: estimates, standard errors and the truth, by parameter."""
    with tempfile.TemporaryDirectory(prefix="twin-coverage-") as tmp:
        folder = Path(tmp)
        for name, text in (("sweep", sweep(3.0)), ("step", step(3.0))):
            make_records(text, folder, name=name, formats=("csv",), seed=seed)
        truth = json.loads((folder / "synthetic_step.truth.json").read_text())["parameters"]
        result = fit(
            [folder / "synthetic_step.csv", folder / "synthetic_sweep.csv"], load_map(folder / "synthetic.map.toml"), ",".join(KEYS), workers=1
        )
    return {"x": [float(v) for v in result.x], "se": [float(v) for v in result.standard_errors], "truth": [truth[k] for k in KEYS]}


@pytest.mark.slow
def test_the_95_percent_intervals_cover_the_truth_in_at_least_90_percent_of_twenty_seeds():
    fits = map_items(one_seed, list(SEEDS), workers=2, progress=False)
    z = np.array([[(x - t) / s for x, s, t in zip(f["x"], f["se"], f["truth"])] for f in fits])
    inside = np.abs(z) < Z95
    for key, column, hits in zip(KEYS, z.T, inside.T):
        print(
            f"{key}: 95 % interval covers the truth in {hits.sum()}/{hits.size}; (estimate - truth) / standard error: mean {column.mean():+.2f}, sd {column.std():.2f}"
        )
    print(f"coverage of the 95 % intervals: {inside.mean():.1%} of {inside.size}")
    assert inside.mean() >= 0.9, z
    # no parameter's estimates on one side: the mean of z stays within 3 standard errors of the mean of 20 draws
    assert np.all(np.abs(z.mean(axis=0)) < 3 * np.maximum(z.std(axis=0), 1.0) / np.sqrt(len(SEEDS))), z.mean(axis=0)
