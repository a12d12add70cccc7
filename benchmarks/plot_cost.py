"""What the run pictures (summary.png, spectra.png) cost a 60 s run, against the issue's 0.5 s budget.

Two measurements:

* end to end: ``twin run scenarios/default.toml --no-record`` (60 s, with the pictures: drawn by the run's painter
  process, :mod:`twin.report.painter`) against the same with ``--no-plots``, each a fresh process, rounds interleaved,
  after one untimed round; the median difference in wall time is what a user waits for the pictures, the one in CPU
  time (the run's process and its painter) what they cost the machine. Other work on the machine distorts both (the
  painter imports on the core the run leaves free): the load average is printed before and after;
* in process, after the run: importing matplotlib's Agg canvas, drawing each picture (first draw and a repeat), and
  the files' sizes (budget: < 200 KB each, for a CI artifact): what a run whose painter failed waits for.

    python benchmarks/plot_cost.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import resource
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


def wall_time(args: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of one ``twin ARGS`` process; CPU time is what a loaded machine distorts least."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "twin", *args], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 1):
        sys.exit(f"twin {' '.join(args)} exited with {proc.returncode}:\n{proc.stdout}{proc.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def in_process(folder: Path) -> None:
    """Draw the pictures of one 60 s run in this process, timing each step."""
    import twin
    from twin.report import run_plots
    from twin.report.plot_digest import digest_of

    run = twin.run_scenario(ROOT / SCENARIO, progress=False)
    t0 = time.perf_counter()
    digest = digest_of(run.channels, run.events, run.result.settle_time_s)
    picture = run_plots.picture_of(run, digest)
    print(f"  digest of the whole channels     {time.perf_counter() - t0:6.3f} s (a run with a folder gathers it chunk by chunk)")
    t0 = time.perf_counter()
    import matplotlib.backends.backend_agg  # noqa: F401 - what the first picture imports
    import matplotlib.figure  # noqa: F401

    print(f"  import matplotlib (Agg canvas)   {time.perf_counter() - t0:6.3f} s")
    for attempt in ("first", "again"):
        times = []
        for name in run_plots.PLOT_FILES:
            t0 = time.perf_counter()
            (folder / name).write_bytes(run_plots.DRAW[name](picture))
            times.append(time.perf_counter() - t0)
        print(f"  {attempt:5}: summary.png {times[0]:6.3f} s, spectra.png {times[1]:6.3f} s (Welch {len(picture.spectra['f_hz'])} bins)")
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
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
        load = os.getloadavg()[0]
        for round_ in range(args.repeats + 1):  # round 0: untimed warm-up
            for name, cmd in cases.items():
                t = wall_time(cmd)
                if round_:
                    times[name].append(t)
        wall = {name: statistics.median(t[0] for t in ts) for name, ts in times.items()}
        cpu = {name: statistics.median(t[1] for t in ts) for name, ts in times.items()}
        print(
            f"{sys.executable}: twin run {SCENARIO} (60 s), median of {args.repeats}; "
            f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after, on {os.cpu_count()} cores"
        )
        print(f"  {'':24} {'wall [s]':>9} {'CPU [s]':>9}")
        for name in cases:
            print(f"  {name:24} {wall[name]:9.3f} {cpu[name]:9.3f}")
        cost = wall["--no-record"] - wall["--no-record --no-plots"]
        print(f"  pictures add (wall)       {cost:+6.3f} s  {'ok' if cost <= BUDGET_S else 'OVER'} (budget {BUDGET_S} s)")
        cost = cpu["--no-record"] - cpu["--no-record --no-plots"]
        print(f"  pictures add (CPU)        {cost:+6.3f} s  (the painter's imports and drawing, on the core the run leaves free)")
        print("in process:")
        in_process(Path(tmp))


if __name__ == "__main__":
    main()
