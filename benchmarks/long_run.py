"""Long runs: wall time, peak resident memory and file sizes of a scenario (the default one) at 60 s, 600 s (and 3600 s).

Each run is a fresh process doing what ``twin run`` does (:func:`twin.run_scenario` writing a run folder,
recordings on unless ``--no-record``); its peak resident memory is ``resource.getrusage(RUSAGE_SELF).ru_maxrss``
at the end (imports included); ``load`` is the machine's 1-minute load average when the run ended (2 cores: above 2,
other work shares them and the times grow). Targets (issue 16): peak RSS <= 450 MB at every duration, flat in the duration
(600 s within 15 % of 60 s); a 3600 s run in <= 3 minutes. A network rig streams its folder the same way
(``--scenario scenarios/rigs/four_post_body_road.toml``: four posts, four springs, 83 channels at 1 kHz).

    python benchmarks/long_run.py [--scenario FILE] [--durations 60 600] [--hour] [--no-record]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "default.toml"

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
t0 = time.perf_counter()
import twin
scenario, seconds, out, record = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3]), sys.argv[4] == "1"
run = twin.run_scenario(scenario, overrides=[f"duration = '{seconds:g} s'"], out=out, record=record)
wall = time.perf_counter() - t0
sizes = {p.name: p.stat().st_size for p in sorted(out.iterdir()) if p.is_file()}
print(json.dumps({"wall_s": wall, "sim_wall_s": run.metrics["wall_time_s"], "status": run.status,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "sizes": sizes}))
"""


def measure(seconds: float, record: bool, scenario: Path = DEFAULT) -> dict:
    """One run of ``scenario`` lasting ``seconds`` [s] in a fresh process: wall times [s], peak RSS [MB], file sizes [bytes]."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        proc = subprocess.run(
            [sys.executable, "-c", CHILD, str(scenario), str(seconds), str(out), "1" if record else "0"],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        if proc.returncode != 0:
            raise SystemExit(f"run of {seconds:g} s failed:\n{proc.stderr}")
        return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[60.0, 600.0], help="simulated durations [s]")
    ap.add_argument("--hour", action="store_true", help="add a 3600 s run (about 3 minutes)")
    ap.add_argument("--no-record", action="store_true", help="without the Rerun and MCAP recordings")
    ap.add_argument("--scenario", type=Path, default=DEFAULT, help="the scenario file (default: scenarios/default.toml)")
    args = ap.parse_args(argv)
    durations = args.durations + ([3600.0] if args.hour and 3600.0 not in args.durations else [])
    print(f"{args.scenario.name}, recording {'off' if args.no_record else 'on'}")
    print(f"{'sim s':>7} {'wall s':>7} {'loop s':>7} {'peak MB':>8} {'load':>5}  files [MB]")
    first = None
    for seconds in durations:
        m = measure(seconds, not args.no_record, args.scenario.resolve())
        first = first or m["peak_rss_mb"]
        files = ", ".join(f"{name} {size / 1e6:.1f}" for name, size in m["sizes"].items() if size > 100_000)
        total = sum(m["sizes"].values()) / 1e6
        print(
            f"{seconds:7.0f} {m['wall_s']:7.1f} {m['sim_wall_s']:7.1f} {m['peak_rss_mb']:8.0f} {os.getloadavg()[0]:5.1f}  {files} (total {total:.0f})"
            f"{'' if m['status'] == 'completed' else '  status ' + m['status']}"
        )
    if len(durations) > 1:
        print(f"peak RSS of the longest / the first: {m['peak_rss_mb'] / first:.2f} (target <= 1.15)")


if __name__ == "__main__":
    main()
