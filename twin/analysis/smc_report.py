"""``twin design smc``: the sliding-mode law's stability region on the linearized twin, its margin, and a few points
of the map run on the nonlinear twin (:mod:`twin.analysis.smc_stability` says how the region is found).

Writes into the output folder ``smc_stability.png`` (the stable region of ``m`` and ``phi`` at each sample rate,
the shipped point marked), ``smc_stability.json`` (the grids, the edges, the margin, the nonlinear checks) and
prints the margin: how far ``m``, ``phi`` and the sample rate may move from the shipped values before the loop
stops being stable, or, for a shipped point outside the region, the nearest stable point of the grid.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..control.smc import SlidingModeLaw
from ..rig.params import RigParams
from ..util.atomic import save_figure, write_text
from ..util.json_values import json_safe
from .smc_stability import StabilityMap, edge, linear_carrier, spectral_radius, stability_map

RATES = (250.0, 500.0, 1000.0, 2000.0)
M_GRID = np.geomspace(0.05, 2000.0, 41)
PHI_GRID = np.geomspace(0.002, 5.0, 35)
CHECKS = (("shipped", 200.0, 0.05), ("inside the region", 20.0, 0.5), ("far outside", 1000.0, 0.005))
"""(what, m [1/s], phi [m/s]) run on the nonlinear twin with the hybrid controller (the velocity filter as mapped)."""


def smc_report(
    out: Path, *, voltage: float = 6.0, velocity_bandwidth: float = 20.0, check_seconds: float = 10.0, echo: Callable[[str], None] = print
) -> int:
    """Map, print and write (module docstring); ``check_seconds`` of the default scenario per nonlinear check (0: none)."""
    params = RigParams()
    law = SlidingModeLaw()
    rates = tuple(r for r in RATES if velocity_bandwidth < r / 2)
    found = stability_map(params, voltage=voltage, rates=rates, m=M_GRID, phi=PHI_GRID, law=law, velocity_bandwidth=velocity_bandwidth)
    carrier = linear_carrier(params, voltage)
    edges = {
        "m_up": edge(carrier, law, 1000.0, velocity_bandwidth, "m", 1.25),
        "m_down": edge(carrier, law, 1000.0, velocity_bandwidth, "m", 0.8),
        "phi_up": edge(carrier, law, 1000.0, velocity_bandwidth, "phi", 1.25),
        "phi_down": edge(carrier, law, 1000.0, velocity_bandwidth, "phi", 0.8),
        "rate_down": edge(carrier, law, 1000.0, velocity_bandwidth, "rate", 0.8),
    }
    shipped = spectral_radius(carrier, law, 1000.0, velocity_bandwidth)
    echo(f"sliding mode (6.25), rho = {law.rho:g} N, K_r = {law.k_r:g} N/m, M = {law.mass:g} kg, on the twin linearized at {voltage:g} V,")
    echo(f"the force applied as Eq. 6.10 (an ideal actuator), the velocity through a {velocity_bandwidth:g} Hz state-variable filter")
    stable_now = edges["m_up"] != law.m
    if stable_now:
        margin = min(edges["m_up"] / law.m, law.m / max(edges["m_down"], 1e-300), edges["phi_up"] / law.phi, law.phi / max(edges["phi_down"], 1e-300))
        echo(f"  shipped m = {law.m:g} 1/s, phi = {law.phi:g} m/s at 1 kHz: stable; spectral radius {shipped:.5f}")
        echo(
            f"  m may rise to {edges['m_up']:.4g} or fall to {edges['m_down']:.4g} 1/s; phi rise to {edges['phi_up']:.4g} or fall to {edges['phi_down']:.4g} m/s;"
        )
        echo(f"  the rate fall to {edges['rate_down']:.4g} Hz; margin (the nearest edge, as a factor): {margin:.3g}")
        nearest = None
    else:
        margin = math.nan
        nearest = _nearest_stable(found, law)
        echo(f"  shipped m = {law.m:g} 1/s, phi = {law.phi:g} m/s at 1 kHz: NOT stable (spectral radius {shipped:.5f}): no margin")
        if nearest is not None:
            echo(
                f"  the nearest stable point of the grid at 1 kHz: m = {nearest[0]:.3g} 1/s, phi = {nearest[1]:.3g} m/s (a factor {nearest[2]:.3g} away)"
            )
    checks = _nonlinear_checks(velocity_bandwidth, check_seconds, found, echo) if check_seconds > 0 else []
    out.mkdir(parents=True, exist_ok=True)
    draw(found, law, out / "smc_stability.png")
    document = {
        "law": {"m": law.m, "rho": law.rho, "phi": law.phi, "k_r": law.k_r, "mass": law.mass},
        "voltage_v": voltage,
        "velocity_bandwidth_hz": velocity_bandwidth,
        "shipped_spectral_radius": shipped,
        "shipped_stable": stable_now,
        "edges": edges,
        "margin_factor": margin,
        "nearest_stable": None if nearest is None else {"m": nearest[0], "phi": nearest[1], "factor": nearest[2]},
        "m_grid": M_GRID.tolist(),
        "phi_grid": PHI_GRID.tolist(),
        "spectral_radius": {f"{rate:g}": grid.tolist() for rate, grid in found.radius.items()},
        "nonlinear_checks": checks,
    }
    write_text(out / "smc_stability.json", json.dumps(json_safe(document), indent=2))
    echo(f"wrote {out / 'smc_stability.png'} and {out / 'smc_stability.json'}")
    return 0


def _nearest(grid: np.ndarray, value: float) -> int:
    return int(np.argmin(np.abs(np.log(grid / value))))


def _nearest_stable(found: StabilityMap, law: SlidingModeLaw) -> tuple[float, float, float] | None:
    """The stable grid point at 1 kHz nearest to the shipped one in log distance: (m, phi, the factor away)."""
    grid = found.radius.get(1000.0)
    if grid is None:
        return None
    best = None
    for i, p in enumerate(found.phi):
        for j, m in enumerate(found.m):
            if grid[i, j] < 1.0:
                d = math.hypot(math.log(m / law.m), math.log(p / law.phi))
                if best is None or d < best[2]:
                    best = (float(m), float(p), d)
    return None if best is None else (best[0], best[1], math.exp(best[2]))


def _nonlinear_checks(velocity_bandwidth: float, seconds: float, found: StabilityMap, echo) -> list[dict[str, Any]]:
    """The hybrid controller on the nonlinear twin (the default scenario, ``seconds`` long) at the :data:`CHECKS` points;
    a check no longer than the scenario's settle time settles for half of it (any ``--check-seconds`` runs)."""
    from ..api import run_scenario
    from ..scenario import load

    root = Path(__file__).resolve().parents[2] / "scenarios" / "default.toml"
    scenario = root if root.is_file() else None
    settle = [f"settle_time={seconds / 2!r}"] if seconds <= load(scenario or "scenarios/default.toml").scenario.settle_time else []
    out = []
    echo(f"  on the nonlinear twin (the hybrid controller, the default scenario, {seconds:g} s, the valve realizing F_adj):")
    for what, m, phi in CHECKS:
        linear = bool(found.radius[1000.0][_nearest(found.phi, phi), _nearest(found.m, m)] < 1.0) if 1000.0 in found.radius else None
        sets = [
            f"duration={seconds!r}",
            *settle,
            f"controller.m={m!r}",
            f"controller.phi={phi!r}",
            f"controller.velocity_bandwidth={velocity_bandwidth!r}",
        ]
        run = run_scenario(scenario or "scenarios/default.toml", overrides=sets)
        ch, t = run.channels, run.channels["t_s"]
        window = t >= run.loaded.scenario.settle_time
        volts = ch["valve_voltage_v"][window]
        row = {
            "what": what,
            "m": m,
            "phi": phi,
            "linear_stable": linear,
            "status": run.status,
            "rms_xs_m": run.metrics["rms_xs_m"],
            "rms_s_m_s": float(np.sqrt(np.mean(np.square(ch["ctrl_s_m_s"][window])))) if "ctrl_s_m_s" in ch else math.nan,
            "valve_voltage_step_rms_v": float(np.sqrt(np.mean(np.square(np.diff(volts))))) if volts.size > 1 else math.nan,
            "bumpstop_hits": run.metrics["bumpstop_hits"],
        }
        out.append(row)
        echo(
            f"    {what:<18} m = {m:<6g} phi = {phi:<6g} linear: {'stable' if linear else 'unstable':<8}  {row['status']}, RMS Xs "
            f"{row['rms_xs_m'] * 1e3:.2f} mm, RMS s {row['rms_s_m_s']:.3f} m/s, valve chatter {row['valve_voltage_step_rms_v']:.3f} V/sample, "
            f"{row['bumpstop_hits']} hits"
        )
    return out


def draw(found: StabilityMap, law: SlidingModeLaw, path: Path) -> None:
    """One panel per sample rate: the stable region of (m, phi) shaded, the edge drawn, the shipped point marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(found.rates)
    fig, axes = plt.subplots(1, n, figsize=(4.0 * n, 4.2), sharey=True, squeeze=False)
    for ax, rate in zip(axes[0], found.rates, strict=True):
        grid = found.radius[rate]
        ax.contourf(found.m, found.phi, (grid < 1.0).astype(float), levels=[-0.5, 0.5, 1.5], colors=["#f4d0cc", "#cfe8cf"])
        ax.contour(found.m, found.phi, grid, levels=[1.0], colors="k", linewidths=1.0)
        ax.plot([law.m], [law.phi], "k*", ms=12, label=f"shipped: m {law.m:g}, phi {law.phi:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("sliding-surface slope m [1/s]")
        ax.set_title(f"{rate:g} Hz sampling", fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("boundary layer phi [m/s]")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        f"sliding mode (6.25) on the twin linearized at {found.voltage:g} V, ideal force, rho = {found.rho:g} N, "
        f"velocity filter {found.velocity_bandwidth:g} Hz: green stable, red not (edge: spectral radius 1)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
