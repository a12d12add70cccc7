"""Issue 27 item 2: the fit's 95 % intervals checked as a statistician would, by their coverage over many noisy records.

Twenty seeds, each three synthetic records of different lengths (a 3 s swept sine at 6.5 V, a 2 s step at 7 V, a 2.7 s
random road with the hybrid controller switching the valve) of the perturbed rig
(:data:`twin.measured.synth.PERTURBATION`), with sensor noise on every channel, the driving base motion's too
(:data:`twin.measured.synth.SENSORS`: 13 um on Xd, 0.25 mm on Xs, 0.86 kPa on Ps), anti-aliased and resampled as a
logger would. Each set is fitted for the three perturbed parameters from the calibrated start values; the interval
estimate -+ 1.96 standard errors must hold the truth in at least 90 % of the 60 cases, and the estimates must not
sit on one side of the truth (a bias the intervals do not cover). The coverage is printed (``pytest -s``).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.test_fit import road, step, sweep
from twin.batch import map_items
from twin.measured import load_map
from twin.measured.fit import Z95, fit
from twin.measured.synth import PERTURBATION, make_records

SEEDS = range(1, 21)
RECORDS = (("sweep", sweep(3.0)), ("step", step(2.0)), ("road", road(2.7)))
"""Three records of different lengths, none dividing another (issue 27's done-when)."""
KEYS = tuple(PERTURBATION)


def one_seed(seed: int) -> dict:
    """The fit of one seed's records: estimates, standard errors and the truth, by parameter."""
    with tempfile.TemporaryDirectory(prefix="twin-coverage-") as tmp:
        folder = Path(tmp)
        for name, text in RECORDS:
            make_records(text, folder, name=name, formats=("csv",), seed=seed)
        truth = json.loads((folder / "synthetic_step.truth.json").read_text())["parameters"]
        paths = [folder / f"synthetic_{name}.csv" for name, _ in RECORDS]
        result = fit(paths, load_map(folder / "synthetic.map.toml"), ",".join(KEYS), workers=1)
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
