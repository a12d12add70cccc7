"""``twin validate``: the validation targets (:mod:`.targets`), measured on the twin and judged.

One row per target (:mod:`.targets`) with the thesis's number, the twin's
number for the ``physical`` model and for the ``thesis`` model, the tolerance
and the verdict. :func:`measure` runs the tests, :func:`build_rows` judges
them, :func:`run` also writes ``validation/report.md`` (:mod:`.report`). The
exit code is 1 if the ``physical`` model fails a row. A failing row says what
failed and, where it is understood, why; nothing is loosened to pass.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import closed_loop, default_job, steps, stiffness, sysid
from . import targets as T
from .linearize import linearize
from .report import MODELS, Measurements, Row, write_report


def measure(
    quick: bool = False, workers: int | None = None, progress: bool | None = None, rig: dict | None = None, models: Sequence[str] = MODELS
) -> Measurements:
    t0 = time.perf_counter()
    static = stiffness.run_static_tests(models, rig, workers, progress)
    step_res = {m: steps.run_steps(steps.AMPLITUDES_IN, m, rig, workers, progress) for m in models}
    sysid_res = {m: sysid.run_grid(sysid.grid(quick, model=m, rig=rig), workers, progress, desc=f"sysid {m}") for m in models}
    dynamic = stiffness.run_dynamic_grid(stiffness.dynamic_cases("physical", quick, rig), workers, progress)
    missing = closed_loop.hybrid_available()
    controllers = ("closed",) + (() if missing else ("hybrid",)) + (() if quick else ("fixed7v",))
    freqs = closed_loop.QUICK_FREQUENCIES if quick else closed_loop.FREQUENCIES
    cl = closed_loop.run_closed_loop(models, controllers, freqs, rig, workers, progress)
    linear = linear_comparison(sysid_res.get("physical", []), rig)
    demand = closed_loop.run_stroke_demand(rig, workers, progress) if "physical" in models else []
    smaller = closed_loop.run_smaller_amplitudes(rig, workers, progress) if "physical" in models and not missing else []
    passive = [c for c in default_job.CONTROLLERS if c != "hybrid" or not missing]
    job = default_job.run_default_job(rig, workers, progress, quick, passive) if "physical" in models else []
    from .common import base_raw, loaded_scenario

    mass = loaded_scenario(base_raw(rig=rig)).scenario.rig.carrier.mass
    return Measurements(static, step_res, sysid_res, dynamic, cl, linear, missing, quick, time.perf_counter() - t0, mass, demand, smaller, job)


def linear_comparison(results: Sequence, rig: dict | None = None) -> list[dict[str, Any]]:
    """Linearizations beside the swept-sine fits of the ``physical`` twin."""
    from .common import base_raw, loaded_scenario

    params = loaded_scenario(base_raw(rig=rig)).scenario.rig
    rows = []
    tangent: dict[float, Any] = {}
    for r in results:
        if not math.isfinite(r.wn):
            continue
        if r.voltage not in tangent:
            tangent[r.voltage] = linearize(params, r.voltage)
        lt = tangent[r.voltage]
        amp = math.sqrt(2.0) * r.dp_rms_pa if math.isfinite(r.dp_rms_pa) else None
        le = linearize(params, r.voltage, pressure_amplitude=amp)
        rows.append(
            {
                "voltage": r.voltage,
                "amplitude_in": r.amplitude_in,
                "valid": r.valid,
                "sysid_wn": r.wn,
                "sysid_zeta": r.zeta,
                "tangent_wn": lt.wn,
                "tangent_zeta": lt.zeta,
                "equivalent_wn": le.wn,
                "equivalent_zeta": le.zeta,
                "dp_amplitude_kpa": (amp or math.nan) / 1e3,
            }
        )
    return rows


# ------------------------------------------------------------------ verdicts
def _pct(x: float) -> str:
    return f"{x * 100:+.1f} %"


def build_rows(m: Measurements) -> list[Row]:
    rows: list[Row] = []
    models = sorted({r.model for r in m.static}, key=MODELS.index)

    # 1-2 static stiffness vs Table 2.3
    for valve, label in (("closed", "closed"), ("open", "open (9 V)")):
        target = T.STATIC_STIFFNESS[valve]
        row = Row(
            f"static_{valve}",
            f"Static stiffness, valve {label} (quasi-static loading, T = {stiffness.STATIC_PERIOD[valve]:g} s)",
            f"Table 2.3: Ke = {target.value:.3g} {target.unit}",
            target.text(),
        )
        for r in m.static:
            if r.valve != valve:
                continue
            err = target.error(r.k_load)
            row.values[r.model] = f"{r.k_load:.4g} N/m ({_pct(err)})"
            row.passed[r.model] = target.within(r.k_load)
            if not row.passed[r.model]:
                row.reasons[r.model] = f"the model's own Eqs. 2.13-2.18 give {r.k_analytic:.4g} N/m at n = {r.polytropic_index:.2f}" + (
                    " (Table 3.1 Ab = 0.0042 m² and l_c/l_o, isothermal)" if r.model == "thesis" else ""
                )
        rows.append(row)

    # 3 the static test vs the analytic formulas
    row = Row("static_analytic", "Static test reproduces the model's own Eqs. 2.13-2.18", "Eqs. 2.13-2.18", T.ANALYTIC_STIFFNESS.text())
    for model in models:
        rs = [r for r in m.static if r.model == model]
        errs = [abs(r.load_error) for r in rs] + [abs(r.spring_error) for r in rs]
        worst = max(errs) if errs else math.nan
        row.values[model] = ", ".join(
            f"{r.valve} {r.k_load:.4g} vs {r.k_analytic:.4g} ({_pct(r.load_error)}; spring force {_pct(r.spring_error)})" for r in rs
        )
        row.passed[model] = bool(errs) and worst <= T.ANALYTIC_STIFFNESS.relative
        if not row.passed[model]:
            row.reasons[model] = f"worst deviation {worst * 100:.1f} %"
    rows.append(row)

    # 4-5 closed-valve steps vs Table 5.2
    row_wn = Row(
        "step_wn",
        "Closed-valve steps 0.2-0.7 in: wn (Eqs. 5.23-5.24)",
        "Table 5.2: " + ", ".join(f"{v[1]:g}" for v in T.TABLE_5_2.values()) + f" {T.STEP_WN.unit}",
        f"{T.STEP_WN.text()} each",
    )
    row_c = Row(
        "step_c",
        "Closed-valve steps 0.2-0.7 in: C = 2 zeta wn, falling with amplitude (Eq. 5.25)",
        "Table 5.2: " + ", ".join(f"{v[0]:g}" for v in T.TABLE_5_2.values()) + f" {T.STEP_C.unit}",
        f"{T.STEP_C.text()} each, falling",
    )
    for model, res in m.steps.items():
        wn = [r.wn for r in res]
        c = [r.c for r in res]
        wn_err = [T.STEP_WN.error(r.wn, r.thesis_wn) for r in res]
        c_err = [T.STEP_C.error(r.c, r.thesis_c) for r in res]
        row_wn.values[model] = (
            ", ".join(f"{x:.2f}" for x in wn) + f" (worst {_pct(max(wn_err, key=abs))})" if all(map(math.isfinite, wn)) else "not measurable"
        )
        row_wn.passed[model] = all(T.STEP_WN.within(r.wn, r.thesis_wn) for r in res)
        if not row_wn.passed[model]:
            bad = [f"{r.amplitude_in:g} in: {r.wn:.2f} ({_pct(e)})" for r, e in zip(res, wn_err) if not T.STEP_WN.within(r.wn, r.thesis_wn)]
            row_wn.reasons[model] = (
                "outside at "
                + "; ".join(bad)
                + f"; damped frequency pi/Tp = {np.nanmean([r.damped_frequency for r in res]):.2f} rad/s (Table 5.2's six pairs all give {T.DAMPED_FREQUENCY.value:.2f})"
            )
        amps = np.array([r.amplitude_in for r in res])
        finite = np.isfinite(c)
        slope = float(np.polyfit(amps[finite], np.array(c)[finite], 1)[0]) if finite.sum() >= 2 else math.nan
        falling = math.isfinite(slope) and slope < 0 and finite[0] and finite[-1] and c[-1] < c[0]
        within = all(T.STEP_C.within(r.c, r.thesis_c) for r in res)
        row_c.values[model] = ", ".join(f"{x:.2f}" for x in c) + (
            f" (worst {_pct(max(c_err, key=lambda e: abs(e) if math.isfinite(e) else 9))}; slope {slope:+.1f} 1/s/in)" if math.isfinite(slope) else ""
        )
        row_c.passed[model] = bool(falling and within)
        if not row_c.passed[model]:
            why = []
            if not falling:
                why.append("C does not fall with amplitude")
            bad = [f"{r.amplitude_in:g} in: {r.c:.2f} ({_pct(e)})" for r, e in zip(res, c_err) if not T.STEP_C.within(r.c, r.thesis_c)]
            if bad:
                why.append(f"outside {T.STEP_C.text()} at " + "; ".join(bad))
            why.append("settling times " + ", ".join(f"{r.settling_time:.2f}" for r in res) + " s")
            row_c.reasons[model] = "; ".join(why)
    rows += [row_wn, row_c]

    # 6-10 swept-sine identification
    grid_note = "quick subset 5, 6.5, 8 V x 0.3, 0.6 in" if m.quick else "5-8 V (0.25 V) x 0.2-0.7 in (0.1 in)"
    r_range = Row(
        "sysid_wn_range",
        f"Swept-sine ID ({grid_note}): wn of the identifiable points",
        f"Figs. 4.11, Eqs. 5.12-5.14: {T.THESIS_WN.text()}",
        T.SYSID_WN.text(),
    )
    r_v = Row("sysid_wn_voltage", "Swept-sine ID: wn falls with valve voltage", "Fig. 4.11: falls with V", "dwn/dV < 0, falling at most amplitudes")
    r_a = Row("sysid_wn_amplitude", "Swept-sine ID: wn rises with amplitude", "Fig. 4.11: rises with Xd", "dwn/dA > 0, rising at most voltages")
    r_z = Row("sysid_zeta_range", "Swept-sine ID: zeta of the identifiable points", f"Fig. 4.12: {T.THESIS_ZETA.text()}", T.SYSID_ZETA.text())
    r_cov = Row(
        "sysid_coverage",
        "Swept-sine ID: no bump-stop hit where the thesis recorded data",
        f"{T.THESIS_RECORDED_POINTS} of 78 points recorded (§4.2.3)",
        f"0 hits at points known recorded; >= {T.THESIS_RECORDED_POINTS} identified (full grid)",
    )
    for model, res in m.sysid.items():
        tr = sysid.trends(res)
        valid = [r for r in res if r.valid]
        r_range.values[model] = f"{tr.wn_min:.2f}-{tr.wn_max:.2f} rad/s ({tr.n_valid} of {tr.n_points} points)"
        out = [r for r in valid if r.wn not in T.SYSID_WN]
        r_range.passed[model] = tr.n_valid > 0 and not out
        if not r_range.passed[model]:
            r_range.reasons[model] = (
                ("outside at " + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in: {r.wn:.2f}" for r in out[:8])) if out else "no identifiable point"
            )
        r_v.values[model] = (
            f"{tr.dwn_dv:+.2f} rad/s per V (falls on {tr.frac_falls_with_voltage * 100:.0f} % of the amplitudes)"
            if math.isfinite(tr.dwn_dv)
            else "n/a"
        )
        r_v.passed[model] = bool(tr.falls_with_voltage) and tr.frac_falls_with_voltage > T.TREND_MAJORITY  # Fig. 4.11: at every amplitude
        r_a.values[model] = (
            f"{tr.dwn_da:+.2f} rad/s per in (rises at {tr.frac_rises_with_amplitude * 100:.0f} % of the voltages)"
            if math.isfinite(tr.dwn_da)
            else "n/a"
        )
        r_a.passed[model] = bool(tr.rises_with_amplitude) and tr.frac_rises_with_amplitude > T.TREND_MAJORITY  # Fig. 4.11: at every voltage
        zout = [r for r in valid if r.zeta not in T.SYSID_ZETA]
        r_z.values[model] = f"{tr.zeta_min:.3f}-{tr.zeta_max:.3f}"
        r_z.passed[model] = tr.n_valid > 0 and not zout
        if not r_z.passed[model]:
            r_z.reasons[model] = (
                ("outside at " + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in: {r.zeta:.3f}" for r in zout[:8]))
                if zout
                else "no identifiable point"
            )
        recorded = [r for r in res if T.thesis_measured(r.voltage, r.amplitude_in) is True]
        hits = [r for r in recorded if not r.valid]
        n_valid = sum(r.valid for r in res)
        full = len(res) == len(sysid.GRID_VOLTAGES) * len(sysid.GRID_AMPLITUDES_IN)
        r_cov.values[model] = (
            f"{len(recorded) - len(hits)} of the {len(recorded)} points the thesis is known to have recorded; "
            f"{n_valid} of {len(res)} identified in all" + (f" (thesis {T.THESIS_RECORDED_POINTS})" if full else "")
        )
        r_cov.passed[model] = not hits and (not full or n_valid >= T.THESIS_RECORDED_POINTS)
        if not r_cov.passed[model]:
            why = []
            if hits:
                why.append(
                    "stops hit at known-recorded "
                    + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in" + (f" ({r.status})" if r.status != "completed" else "") for r in hits[:12])
                    + ("; ..." if len(hits) > 12 else "")
                )
            if full and n_valid < T.THESIS_RECORDED_POINTS:
                why.append(f"{n_valid} points identified, fewer than the thesis's {T.THESIS_RECORDED_POINTS}")
            r_cov.reasons[model] = "; ".join(why)
        for rr in (r_v, r_a):
            if not rr.passed[model]:
                rr.reasons[model] = (
                    f"plane fit wn = a + b V + c A over {tr.n_valid} identifiable points"
                    if math.isfinite(tr.dwn_dv)
                    else f"not measurable: {tr.n_valid} identifiable points do not span both voltage and amplitude"
                )
    rows += [r_range, r_v, r_a, r_z, r_cov]

    # 11 closed loop
    row = Row(
        "closed_loop",
        "§7.3.1 1 in sines 5-30 rad/s: closed valve hits the stops near resonance; hybrid stays inside the stroke and isolates 14-25 rad/s",
        "Fig. 7.23",
        f"closed hits; hybrid 0 hits; hybrid Xs/Xd < {T.ISOLATION_RATIO:g} at 14.1, 25 rad/s",
    )
    for model in models:
        if m.hybrid_missing:
            row.values[model] = "not available (hybrid controller missing)"
            row.passed[model] = None
            row.reasons[model] = m.hybrid_missing
            continue
        ok, summary = closed_loop.verdict(m.closed_loop, model)
        row.values[model] = summary
        row.passed[model] = ok
        if not ok:
            row.reasons[model] = (
                summary
                + relaxation_bound(m.static, model)
                + (stroke_demand_summary(m.stroke_demand) + smaller_amplitudes_summary(m.smaller) if model == "physical" else "")
            )
    rows.append(row)
    return rows


def relaxation_bound(static: Sequence, model: str) -> str:
    """The least peak transmissibility any fixed valve opening can give the ``physical`` model (text; "" otherwise).

    An air spring with an accumulator behind a fixed restriction is a relaxation isolator: the
    open-valve stiffness K_o in parallel with K_c - K_o in series with the restriction. Its
    peak |Xs/Xd| is at least 1 + 2/N, N = (K_c - K_o)/K_o, whatever the restriction (the
    optimum; bag damping and friction lower it a little). K_c and K_o are the model's own
    adiabatic Eqs. 2.15-2.16 (the resonance is adiabatic). Not for the ``thesis`` model: its
    Aeff slope switches from l_c to l_o whenever the valve passes air, so it is no single
    relaxation element.
    """
    if model != "physical":
        return ""
    k = {r.valve: r.k_adiabatic for r in static if r.model == model}
    kc, ko = k.get("closed", math.nan), k.get("open", math.nan)
    if not (math.isfinite(kc) and math.isfinite(ko) and 0.0 < ko < kc):
        return ""
    n = (kc - ko) / ko
    tc, to = T.STATIC_STIFFNESS["closed"].value, T.STATIC_STIFFNESS["open"].value
    return (
        f"; relaxation-isolator bound: with this model's adiabatic stiffness {kc:.4g} N/m closed / {ko:.4g} N/m open "
        f"(N = {n:.2f}) no fixed valve opening brings the peak |Xs/Xd| below 1 + 2/N = {1 + 2 / n:.2f} (Table 2.3's "
        f"{tc:.3g} / {to:.3g} N/m: {1 + 2 * to / (tc - to):.2f})"
    )


def smaller_amplitudes_summary(rows: Sequence[dict[str, Any]]) -> str:
    """One clause: the row's criteria judged at each smaller amplitude ("" without rows)."""
    parts = []
    for a in sorted({r["amplitude_in"] for r in rows}):
        ok, summary = closed_loop.verdict([r for r in rows if r["amplitude_in"] == a], "physical")
        parts.append(f"at {a:g} in {summary} ({'all criteria met' if ok else 'not all criteria met'})")
    if not parts:
        return ""
    return f"; the same runs at the calibration data's amplitudes: {'; '.join(parts)} (table 'The same comparison at 0.5 and 0.7 in')"


def stroke_demand_summary(rows: Sequence[dict[str, Any]]) -> str:
    """One clause: the least stroke any fixed voltage needs at each demand frequency, stops removed ("" without rows)."""
    parts = []
    for w in sorted({r["frequency"] for r in rows}):
        valid = [r for r in rows if r["frequency"] == w and math.isfinite(r["max_abs_xr_in"])]
        if valid:
            best = min(valid, key=lambda r: r["max_abs_xr_in"])
            parts.append(f"{best['max_abs_xr_in']:.2f} in at {w:g} rad/s ({best['voltage']:g} V, Xs/Xd {best['isolation_ratio']:.2f})")
    if not parts:
        return ""
    return f"; with the stops and pressure interlocks out of the way the best fixed voltage needs +-{', +-'.join(parts)} against the +-2 in stroke (table 'Stroke a 1 in sine needs')"


def run(
    out: Path = Path("validation"), quick: bool = False, workers: int | None = None, progress: bool | None = None, rig: dict | None = None
) -> tuple[Path, list[Row], int]:
    """Measure, judge, write the report. Returns (report path, rows, exit code: 1 if a ``physical`` row fails)."""
    m = measure(quick, workers, progress, rig)
    rows = build_rows(m)
    path = write_report(out, m, rows)
    failed = any(r.passed.get("physical") is False for r in rows)
    return path, rows, 1 if failed else 0
