"""What the run pictures (summary.png, spectra.png) cost a 60 s run, against the issue's 0.5 s budget.

Two measurements:

* end to end: ``twin run scenarios/default.toml --no-record`` (60 s, with the pictures) against the same with
  ``--no-plots``, each a fresh process, rounds interleaved, after one untimed round; the median difference is
  what a user waits for the pictures (matplotlib's import included);
* in process, after the run: importing matplotlib's Agg canvas, drawing and writing each picture (first draw
  and a repeat), and the files' sizes (budget: < 200 KB each, for a CI artifact).

    python benchmarks/plot_cost.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = "scenarios/default.toml"
BUDGET_S = 0.5
SIZE_BUDGET = 200_000


def wall_time(args: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "twin", *args], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode not in (0, 1):
        sys.exit(f"twin {' '.join(args)} exited with {proc.returncode}:\n{proc.stdout}{proc.stderr}")
    return time.perf_counter() - t0


def in_process(folder: Path) -> None:
    """Draw the pictures of one 60 s run in this process, timing each step."""
    import twin
    from twin.report import run_plots

    run = twin.run_scenario(ROOT / SCENARIO, progress=False)
    t0 = time.perf_counter()
    import matplotlib.backends.backend_agg  # noqa: F401 - what the first picture imports
    import matplotlib.figure  # noqa: F401

    print(f"  import matplotlib (Agg canvas)   {time.perf_counter() - t0:6.3f} s")
    for attempt in ("first", "again"):
        t0 = time.perf_counter()
        run_plots.summary(run, folder / run_plots.SUMMARY_NAME)
        t1 = time.perf_counter()
        data = run_plots.spectra_data(run)
        assert not isinstance(data, str), data
        run_plots.spectra(run, folder / run_plots.SPECTRA_NAME, data)
        t2 = time.perf_counter()
        print(f"  {attempt:5}: summary.png {t1 - t0:6.3f} s, spectra.png {t2 - t1:6.3f} s (Welch {len(data['f_hz'])} bins)")
    for name in run_plots.PLOT_FILES:
        size = (folder / name).stat().st_size
        print(f"  {name:12} {size / 1e3:6.1f} KB  {'ok' if size < SIZE_BUDGET else 'OVER'} (budget {SIZE_BUDGET / 1e3:.0f} KB)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timed rounds of the end-to-end pair (the median is printed)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="twin-plot-cost-") as tmp:
        common = ["run", SCENARIO, "--no-record", "--progress", "off", "--out", str(Path(tmp) / "run")]
        cases = {"--no-record": common, "--no-record --no-plots": [*common, "--no-plots"]}
        times: dict[str, list[float]] = {name: [] for name in cases}
        for round_ in range(args.repeats + 1):  # round 0: untimed warm-up
            for name, cmd in cases.items():
                t = wall_time(cmd)
                if round_:
                    times[name].append(t)
        median = {name: statistics.median(ts) for name, ts in times.items()}
        print(f"{sys.executable}: twin run {SCENARIO} (60 s), median of {args.repeats}, wall time in s")
        for name, m in median.items():
            print(f"  {name:24} {m:6.3f}  ({min(times[name]):.3f}-{max(times[name]):.3f})")
        cost = median["--no-record"] - median["--no-record --no-plots"]
        print(f"  pictures add              {cost:+6.3f} s  {'ok' if cost <= BUDGET_S else 'OVER'} (budget {BUDGET_S} s)")
        print("in process:")
        in_process(Path(tmp))


if __name__ == "__main__":
    main()
