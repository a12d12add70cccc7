"""The accumulator's piston against the best fixed accumulator volume (issue 26 item 4, thesis future work 3).

    python examples/piston/study.py [--duration 20] [--out piston_study.png]

On the three random excitations of Table 7.3 and an ISO 8608 class B road at 15 m/s, it runs the thesis rig with a
piston accumulator (``wang2012_piston``)

* with the piston held, over a grid of accumulator volumes (2.5, 5, 10, 20, 40 gal) and valve voltages (6, 7.5, 9 V):
  each a retrimmed passive rig; the best of the grid by RMS Xs is "the best fixed volume";
* with the piston making a skyhook force (``piston_skyhook.py``) at c_sky 1 and 3 kN s/m, the valve at 9 V;

and prints RMS Xs, the Wk-weighted acceleration, the bump-stop hits and the piston actuator's energy (the work it
did where it pushed) and net work, then draws the comparison (PNG).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import twin

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from piston_skyhook import PistonSkyhook  # noqa: E402 - the example's own law, beside this file

EXCITATIONS = {
    "Table 7.3 case 1": {"type": "sum_of_sines", "table": "7.3", "row": 1, "ramp_time": "2 s"},
    "Table 7.3 case 2": {"type": "sum_of_sines", "table": "7.3", "row": 2, "ramp_time": "2 s"},
    "Table 7.3 case 3": {"type": "sum_of_sines", "table": "7.3", "row": 3, "ramp_time": "2 s"},
    "ISO 8608 B, 15 m/s": {"type": "iso8608", "road_class": "B", "speed": "15 m/s", "ramp_time": "2 s"},
}
VOLUMES_GAL = (2.5, 5.0, 10.0, 20.0, 40.0)
VOLTS = (6.0, 7.5, 9.0)
GAINS = (1000.0, 3000.0)


def scenario(excitation: dict, duration: float, controller: dict, volume_gal: float = 5.0) -> dict:
    return {
        "name": "piston_study",
        "duration": duration,
        "settle_time": 5.0,
        "seed": 1,
        "rig": {"description": "wang2012_piston", "volumes": {"accumulator": {"volume": f"{volume_gal} gal"}}},
        "excitation": excitation,
        "controller": controller,
    }


def row(run) -> dict:
    m = run.metrics
    return {
        "rms_xs_mm": m["rms_xs_m"] * 1e3,
        "wk": m["rms_as_wk_m_s2"],
        "hits": m["bumpstop_hits"],
        "energy_kj": m["piston_energy_accumulator_j"] * 1e-3,
        "work_kj": m["piston_work_accumulator_j"] * 1e-3,
    }


def main() -> int:
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("--duration", type=float, default=20.0, help="seconds per run (default 20)")
    args.add_argument("--out", type=Path, default=Path("piston_study.png"), help="the picture (default piston_study.png)")
    opts = args.parse_args()
    results = {}
    for name, excitation in EXCITATIONS.items():
        fixed = []
        for volume in VOLUMES_GAL:
            for volts in VOLTS:
                run = twin.run_scenario(scenario(excitation, opts.duration, {"type": "fixed", "voltage": volts}, volume))
                fixed.append((f"{volume:g} gal, {volts:g} V", row(run)))
        best = min((f for f in fixed if f[1]["hits"] == 0), key=lambda f: f[1]["rms_xs_mm"], default=min(fixed, key=lambda f: f[1]["rms_xs_mm"]))
        active = []
        for gain in GAINS:
            run = twin.run_scenario(scenario(excitation, opts.duration, {"type": "closed"}), controller=PistonSkyhook(1000.0, c_sky=gain))
            active.append((f"piston skyhook {gain / 1000:g} kN s/m", row(run)))
        results[name] = (best, active, fixed)
        print(f"{name}:")
        for label, r in [best, *active]:
            print(
                f"  {label:<30} RMS Xs {r['rms_xs_mm']:6.2f} mm   Wk {r['wk']:.3f} m/s^2   hits {r['hits']:3d}   "
                f"piston energy {r['energy_kj']:7.2f} kJ (net {r['work_kj']:+.2f} kJ)"
            )
        print(f"  (best fixed of {len(fixed)}: {best[0]})")
    draw(results, opts.out, opts.duration)
    print(f"wrote {opts.out}")
    return 0


def draw(results: dict, path: Path, duration: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.6))
    width = 0.26
    for k in range(1 + len(GAINS)):
        values = [([results[n][0]] + results[n][1])[k][1] for n in names]
        label = "best fixed volume and voltage" if k == 0 else results[names[0]][1][k - 1][0]
        xs = [i + (k - 1) * width for i in range(len(names))]
        ax.bar(xs, [v["rms_xs_mm"] for v in values], width, label=label, color=f"C{k}")
        bx.bar(xs, [v["energy_kj"] / duration * 1e3 for v in values], width, color=f"C{k}")
        for i, (x, v) in enumerate(zip(xs, values, strict=True)):
            note = results[names[i]][0][0] if k == 0 else ""  # the best fixed volume and voltage, on its bar
            note += f" {v['hits']} hits" if v["hits"] else ""
            if note:
                ax.annotate(note.strip(), (x, v["rms_xs_mm"]), ha="center", va="bottom", fontsize=6.5, rotation=90)
    for axis in (ax, bx):
        axis.set_xticks(range(len(names)), names, fontsize=8)
        axis.grid(axis="y", alpha=0.3)
    top = max(v["rms_xs_mm"] for n in names for _, v in [results[n][0], *results[n][1]])
    ax.set_ylim(0, 1.3 * top)  # room for the notes above the bars
    ax.set_ylabel("RMS Xs (carrier) [mm]")
    ax.set_title("carrier motion after the 5 s settle time", fontsize=9)
    ax.legend(fontsize=8)
    bx.set_ylabel("piston actuator power [W]")
    bx.set_title("mean power the piston's actuator spends (its work where it pushed / run time)", fontsize=9)
    fig.suptitle("wang2012_piston: the accumulator's piston as a skyhook actuator against the best fixed volume", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
