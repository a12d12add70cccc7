"""What the run pictures (summary.png, spectra.png) cost a 60 s run, against the issue's 0.5 s budget.

Two measurements:

* end to end: ``twin run scenarios/default.toml --no-record`` (60 s, with the pictures: drawn by the run's painter
  process, :mod:`twin.report.painter`) against the same with ``--no-plots``, each a fresh process, in pairs whose order
  alternates, after one untimed pair. Each run's wall time is split into its stepping (``wall_time_s`` of its
  ``metrics.json``) and the rest (imports, set-up, the end of the run, the interpreter's exit): the pictures' cost is
  what they add outside the stepping (the wait for them at the end) plus what they add to the stepping (the painter
  importing on the core the run leaves free), each the median of the pairs' differences, with the quartiles: this
  VM's speed swings by tens of percent within seconds, and most of a pair's difference in total wall time is that.
  The CPU time (the run's process and its painter) is what the pictures cost the machine. The load average is
  printed before and after;
* in process, after the run: importing matplotlib's Agg canvas, drawing each picture (first draw and a repeat), and
  the files' sizes (budget: < 200 KB each, for a CI artifact): what a run whose painter failed waits for.

    python benchmarks/plot_cost.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import json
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


def timed_run(args: list[str], folder: Path) -> tuple[float, float, float]:
    """Wall, stepping and CPU (user + system) seconds of one ``twin ARGS`` process writing ``folder``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "twin", *args], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 1):
        sys.exit(f"twin {' '.join(args)} exited with {proc.returncode}:\n{proc.stdout}{proc.stderr}")
    stepping = json.loads((folder / "metrics.json").read_text())["wall_time_s"]
    return wall, stepping, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def spread(values: list[float]) -> str:
    """Median and quartiles of ``values``, as ``+0.123 s (0.100 to 0.150)``."""
    q1, median, q3 = statistics.quantiles(values, n=4, method="inclusive") if len(values) > 1 else values * 3
    return f"{median:+6.3f} s  (quartiles {q1:+.3f} to {q3:+.3f})"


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
    ap.add_argument("--repeats", type=int, default=7, help="timed pairs of end-to-end runs (the medians are printed)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="twin-plot-cost-") as tmp:
        folder = Path(tmp) / "run"
        common = ["run", SCENARIO, "--no-record", "--progress", "off", "--out", str(folder)]
        cases = {"--no-record": common, "--no-record --no-plots": [*common, "--no-plots"]}
        times: dict[str, list[tuple[float, float, float]]] = {name: [] for name in cases}
        load = os.getloadavg()[0]
        for round_ in range(args.repeats + 1):  # round 0: untimed warm-up
            for name in list(cases) if round_ % 2 else list(cases)[::-1]:
                t = timed_run(cases[name], folder)
                if round_:
                    times[name].append(t)
        print(
            f"{sys.executable}: twin run {SCENARIO} (60 s), {args.repeats} pairs; "
            f"load average {load:.2f} before, {os.getloadavg()[0]:.2f} after, on {os.cpu_count()} cores"
        )
        print(f"  {'medians':24} {'wall [s]':>9} {'stepping':>9} {'the rest':>9} {'CPU [s]':>9}")
        for name, ts in times.items():
            wall, stepping, cpu = (statistics.median(t[k] for t in ts) for k in range(3))
            print(f"  {name:24} {wall:9.3f} {stepping:9.3f} {statistics.median(t[0] - t[1] for t in ts):9.3f} {cpu:9.3f}")
        plots, bare = times["--no-record"], times["--no-record --no-plots"]
        rest = [(a[0] - a[1]) - (b[0] - b[1]) for a, b in zip(plots, bare)]
        stepping = [a[1] - b[1] for a, b in zip(plots, bare)]
        total = [a[0] - b[0] for a, b in zip(plots, bare)]
        cost = statistics.median(rest) + statistics.median(stepping)
        print("  the pictures add, per pair (with minus without):")
        print(f"    outside the stepping     {spread(rest)}  the wait for them at the end of the run")
        print(f"    to the stepping          {spread(stepping)}  the painter importing beside it")
        print(f"    in all                   {cost:+6.3f} s  {'ok' if cost <= BUDGET_S else 'OVER'} (budget {BUDGET_S} s; the two medians' sum)")
        print(f"    total wall, unsplit      {spread(total)}  (mostly the VM's swings)")
        print(f"    CPU                      {spread([a[2] - b[2] for a, b in zip(plots, bare)])}  the painter's imports and drawing")
        print("in process:")
        in_process(Path(tmp))


if __name__ == "__main__":
    main()
