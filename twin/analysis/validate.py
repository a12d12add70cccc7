"""``twin validate``: the SPEC §3.4 targets, measured on the twin, in ``validation/report.md``.

One row per target with the thesis's number, the twin's number for the
``physical`` model and for the ``thesis`` model, the tolerance and the
verdict; the figures beside the thesis figures they mirror. The exit code is 1
if the ``physical`` model fails a row. A failing row says what failed and,
where it is understood, why; nothing is loosened to pass.
"""

from __future__ import annotations

import datetime as _dt
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .. import __version__
from ..control.mapping import APPENDIX_D
from . import closed_loop, plots, steps, stiffness, sysid
from . import targets as T
from .common import write_csv
from .linearize import linearize

MODELS = ("physical", "thesis")


@dataclass
class Row:
    key: str
    target: str
    thesis: str
    tolerance: str
    values: dict[str, str] = field(default_factory=dict)  # model -> shown value
    passed: dict[str, bool | None] = field(default_factory=dict)  # model -> verdict (None: not available)
    reasons: dict[str, str] = field(default_factory=dict)  # model -> why it failed / detail

    def cell(self, model: str) -> str:
        v = self.values.get(model, "-")
        p = self.passed.get(model)
        mark = "n/a" if p is None else ("pass" if p else "**FAIL**")
        return f"{v} ({mark})"


# ------------------------------------------------------------------ the run
@dataclass
class Measurements:
    static: list
    steps: dict[str, list]
    sysid: dict[str, list]
    dynamic: list
    closed_loop: list
    linear: list
    hybrid_missing: str | None
    quick: bool
    wall_time_s: float = 0.0
    carrier_mass: float = math.nan  # kg, of the measured rig (overrides included)
    stroke_demand: list = field(default_factory=list)  # closed_loop.run_stroke_demand rows (physical model)
    smaller: list = field(default_factory=list)  # closed_loop.run_smaller_amplitudes rows (physical model)


def measure(quick: bool = False, workers: int | None = None, progress: bool | None = None, rig: dict | None = None,
            models: Sequence[str] = MODELS) -> Measurements:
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
    from .common import base_raw, loaded_scenario

    mass = loaded_scenario(base_raw(rig=rig)).scenario.rig.carrier.mass
    return Measurements(static, step_res, sysid_res, dynamic, cl, linear, missing, quick, time.perf_counter() - t0, mass, demand, smaller)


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
        rows.append({
            "voltage": r.voltage, "amplitude_in": r.amplitude_in, "valid": r.valid,
            "sysid_wn": r.wn, "sysid_zeta": r.zeta,
            "tangent_wn": lt.wn, "tangent_zeta": lt.zeta,
            "equivalent_wn": le.wn, "equivalent_zeta": le.zeta, "dp_amplitude_kpa": (amp or math.nan) / 1e3,
        })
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
        row = Row(f"static_{valve}", f"Static stiffness, valve {label} (quasi-static loading, T = {stiffness.STATIC_PERIOD[valve]:g} s)",
                  f"Table 2.3: Ke = {target.value:.3g} {target.unit}", target.text())
        for r in m.static:
            if r.valve != valve:
                continue
            err = target.error(r.k_load)
            row.values[r.model] = f"{r.k_load:.4g} N/m ({_pct(err)})"
            row.passed[r.model] = target.within(r.k_load)
            if not row.passed[r.model]:
                row.reasons[r.model] = (f"the model's own Eqs. 2.13-2.18 give {r.k_analytic:.4g} N/m at n = {r.polytropic_index:.2f}"
                                        + (" (Table 3.1 Ab = 0.0042 m² and l_c/l_o, isothermal)" if r.model == "thesis" else ""))
        rows.append(row)

    # 3 the static test vs the analytic formulas
    row = Row("static_analytic", "Static test reproduces the model's own Eqs. 2.13-2.18", "Eqs. 2.13-2.18", T.ANALYTIC_STIFFNESS.text())
    for model in models:
        rs = [r for r in m.static if r.model == model]
        errs = [abs(r.load_error) for r in rs] + [abs(r.spring_error) for r in rs]
        worst = max(errs) if errs else math.nan
        row.values[model] = ", ".join(f"{r.valve} {r.k_load:.4g} vs {r.k_analytic:.4g} ({_pct(r.load_error)}; spring force {_pct(r.spring_error)})" for r in rs)
        row.passed[model] = bool(errs) and worst <= T.ANALYTIC_STIFFNESS.relative
        if not row.passed[model]:
            row.reasons[model] = f"worst deviation {worst * 100:.1f} %"
    rows.append(row)

    # 4-5 closed-valve steps vs Table 5.2
    row_wn = Row("step_wn", "Closed-valve steps 0.2-0.7 in: wn (Eqs. 5.23-5.24)", "Table 5.2: " + ", ".join(f"{v[1]:g}" for v in T.TABLE_5_2.values()) + f" {T.STEP_WN.unit}",
                 f"{T.STEP_WN.text()} each")
    row_c = Row("step_c", "Closed-valve steps 0.2-0.7 in: C = 2 zeta wn, falling with amplitude (Eq. 5.25)", "Table 5.2: " + ", ".join(f"{v[0]:g}" for v in T.TABLE_5_2.values()) + f" {T.STEP_C.unit}",
                f"{T.STEP_C.text()} each, falling")
    for model, res in m.steps.items():
        wn = [r.wn for r in res]
        c = [r.c for r in res]
        wn_err = [T.STEP_WN.error(r.wn, r.thesis_wn) for r in res]
        c_err = [T.STEP_C.error(r.c, r.thesis_c) for r in res]
        row_wn.values[model] = ", ".join(f"{x:.2f}" for x in wn) + f" (worst {_pct(max(wn_err, key=abs))})" if all(map(math.isfinite, wn)) else "not measurable"
        row_wn.passed[model] = all(T.STEP_WN.within(r.wn, r.thesis_wn) for r in res)
        if not row_wn.passed[model]:
            bad = [f"{r.amplitude_in:g} in: {r.wn:.2f} ({_pct(e)})" for r, e in zip(res, wn_err) if not T.STEP_WN.within(r.wn, r.thesis_wn)]
            row_wn.reasons[model] = "outside at " + "; ".join(bad) + f"; damped frequency pi/Tp = {np.nanmean([r.damped_frequency for r in res]):.2f} rad/s (Table 5.2's six pairs all give {T.DAMPED_FREQUENCY.value:.2f})"
        amps = np.array([r.amplitude_in for r in res])
        finite = np.isfinite(c)
        slope = float(np.polyfit(amps[finite], np.array(c)[finite], 1)[0]) if finite.sum() >= 2 else math.nan
        falling = math.isfinite(slope) and slope < 0 and finite[0] and finite[-1] and c[-1] < c[0]
        within = all(T.STEP_C.within(r.c, r.thesis_c) for r in res)
        row_c.values[model] = ", ".join(f"{x:.2f}" for x in c) + (f" (worst {_pct(max(c_err, key=lambda e: abs(e) if math.isfinite(e) else 9))}; slope {slope:+.1f} 1/s/in)" if math.isfinite(slope) else "")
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
    r_range = Row("sysid_wn_range", f"Swept-sine ID ({grid_note}): wn of the identifiable points", f"Figs. 4.11, Eqs. 5.12-5.14: {T.THESIS_WN.text()}", T.SYSID_WN.text())
    r_v = Row("sysid_wn_voltage", "Swept-sine ID: wn falls with valve voltage", "Fig. 4.11: falls with V", "dwn/dV < 0, falling at most amplitudes")
    r_a = Row("sysid_wn_amplitude", "Swept-sine ID: wn rises with amplitude", "Fig. 4.11: rises with Xd", "dwn/dA > 0, rising at most voltages")
    r_z = Row("sysid_zeta_range", "Swept-sine ID: zeta of the identifiable points", f"Fig. 4.12: {T.THESIS_ZETA.text()}", T.SYSID_ZETA.text())
    r_cov = Row("sysid_coverage", "Swept-sine ID: no bump-stop hit where the thesis recorded data", f"{T.THESIS_RECORDED_POINTS} of 78 points recorded (§4.2.3)",
                f"0 hits at points known recorded; >= {T.THESIS_RECORDED_POINTS} identified (full grid)")
    for model, res in m.sysid.items():
        tr = sysid.trends(res)
        valid = [r for r in res if r.valid]
        r_range.values[model] = f"{tr.wn_min:.2f}-{tr.wn_max:.2f} rad/s ({tr.n_valid} of {tr.n_points} points)"
        out = [r for r in valid if r.wn not in T.SYSID_WN]
        r_range.passed[model] = tr.n_valid > 0 and not out
        if not r_range.passed[model]:
            r_range.reasons[model] = ("outside at " + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in: {r.wn:.2f}" for r in out[:8])) if out else "no identifiable point"
        r_v.values[model] = f"{tr.dwn_dv:+.2f} rad/s per V (falls on {tr.frac_falls_with_voltage * 100:.0f} % of the amplitudes)" if math.isfinite(tr.dwn_dv) else "n/a"
        r_v.passed[model] = bool(tr.falls_with_voltage) and tr.frac_falls_with_voltage > T.TREND_MAJORITY  # Fig. 4.11: at every amplitude
        r_a.values[model] = f"{tr.dwn_da:+.2f} rad/s per in (rises at {tr.frac_rises_with_amplitude * 100:.0f} % of the voltages)" if math.isfinite(tr.dwn_da) else "n/a"
        r_a.passed[model] = bool(tr.rises_with_amplitude) and tr.frac_rises_with_amplitude > T.TREND_MAJORITY  # Fig. 4.11: at every voltage
        zout = [r for r in valid if r.zeta not in T.SYSID_ZETA]
        r_z.values[model] = f"{tr.zeta_min:.3f}-{tr.zeta_max:.3f}"
        r_z.passed[model] = tr.n_valid > 0 and not zout
        if not r_z.passed[model]:
            r_z.reasons[model] = ("outside at " + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in: {r.zeta:.3f}" for r in zout[:8])) if zout else "no identifiable point"
        recorded = [r for r in res if T.thesis_measured(r.voltage, r.amplitude_in) is True]
        hits = [r for r in recorded if not r.valid]
        n_valid = sum(r.valid for r in res)
        full = len(res) == len(sysid.GRID_VOLTAGES) * len(sysid.GRID_AMPLITUDES_IN)
        r_cov.values[model] = (f"{len(recorded) - len(hits)} of the {len(recorded)} points the thesis is known to have recorded; "
                               f"{n_valid} of {len(res)} identified in all" + (f" (thesis {T.THESIS_RECORDED_POINTS})" if full else ""))
        r_cov.passed[model] = not hits and (not full or n_valid >= T.THESIS_RECORDED_POINTS)
        if not r_cov.passed[model]:
            why = []
            if hits:
                why.append("stops hit at known-recorded " + "; ".join(f"{r.voltage:g} V {r.amplitude_in:g} in" + (f" ({r.status})" if r.status != "completed" else "") for r in hits[:12]) + ("; ..." if len(hits) > 12 else ""))
            if full and n_valid < T.THESIS_RECORDED_POINTS:
                why.append(f"{n_valid} points identified, fewer than the thesis's {T.THESIS_RECORDED_POINTS}")
            r_cov.reasons[model] = "; ".join(why)
        for rr in (r_v, r_a):
            if not rr.passed[model]:
                rr.reasons[model] = (f"plane fit wn = a + b V + c A over {tr.n_valid} identifiable points" if math.isfinite(tr.dwn_dv)
                                     else f"not measurable: {tr.n_valid} identifiable points do not span both voltage and amplitude")
    rows += [r_range, r_v, r_a, r_z, r_cov]

    # 11 closed loop
    row = Row("closed_loop", "§7.3.1 1 in sines 5-30 rad/s: closed valve hits the stops near resonance; hybrid stays inside the stroke and isolates 14-25 rad/s",
              "Fig. 7.23", f"closed hits; hybrid 0 hits; hybrid Xs/Xd < {T.ISOLATION_RATIO:g} at 14.1, 25 rad/s")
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
            row.reasons[model] = summary + relaxation_bound(m.static, model) + (
                stroke_demand_summary(m.stroke_demand) + smaller_amplitudes_summary(m.smaller) if model == "physical" else "")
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
    return (f"; relaxation-isolator bound: with this model's adiabatic stiffness {kc:.4g} N/m closed / {ko:.4g} N/m open "
            f"(N = {n:.2f}) no fixed valve opening brings the peak |Xs/Xd| below 1 + 2/N = {1 + 2 / n:.2f} (Table 2.3's "
            f"{tc:.3g} / {to:.3g} N/m: {1 + 2 * to / (tc - to):.2f})")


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


def damping_comparison(results: Sequence, mass: float) -> list[dict[str, Any]]:
    """Eq. 7.2 ``C = 2 zeta wn M`` of the swept-sine fits beside the thesis's, read off Appendix D.

    Appendix D's fits of V = f(C) were made from Figs. 4.11-4.12 through Eq. 7.2, so each
    row's ranges give three measured points per amplitude: where mapping 1 starts (its
    C_min at V_min), the peak (mapping 1's end = mapping 2's start) and where mapping 2
    ends (its C_min at 8 V). ``mass`` is M [kg].
    """
    by_point = {(round(r.voltage, 2), round(r.amplitude_in, 2)): r for r in results}
    rows = []
    for rising, falling in zip(APPENDIX_D[1], APPENDIX_D[2]):
        corners = ((rising.v_min, rising.c_min, "mapping 1 start"), (rising.v_max, rising.c_max, "peak"),
                   (falling.v_max, falling.c_min, "mapping 2 end"))
        for v, c_thesis, where in corners:
            r = by_point.get((round(v, 2), round(rising.amplitude_in, 2)))
            twin_c = 2.0 * r.zeta * r.wn * mass if r is not None and r.valid else math.nan
            rows.append({"amplitude_in": rising.amplitude_in, "voltage": v, "point": where, "thesis_c": c_thesis, "twin_c": twin_c,
                         "twin_wn": r.wn if r is not None and r.valid else math.nan, "twin_zeta": r.zeta if r is not None and r.valid else math.nan,
                         "state": "not run" if r is None else ("identified" if r.valid else ("stops hit" if r.bumpstop_hits else (r.status or "no fit")))})
    return rows


# ------------------------------------------------------------------ report
def _calibration_state() -> str:
    from ..params import calibration_state

    return calibration_state()


def write_report(out: Path, m: Measurements, rows: list[Row]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    figs = {
        "static": plots.static(m.static, out / "static_stiffness.png"),
        "loops": plots.dynamic_loops(m.dynamic, out / "dynamic_loops.png"),
        "kd": plots.dynamic_stiffness(m.dynamic, out / "dynamic_stiffness.png"),
        "steps_physical": plots.steps(m.steps["physical"], out / "steps_physical.png") if "physical" in m.steps else None,
        "steps_thesis": plots.steps(m.steps["thesis"], out / "steps_thesis.png") if "thesis" in m.steps else None,
        "closed_loop": plots.closed_loop([r for r in m.closed_loop if r["model"] == "physical"], out / "closed_loop_physical.png"),
    }
    lin = {}
    for r in m.linear:
        lin.setdefault(r["voltage"], []).append((r["equivalent_wn"], r["equivalent_zeta"]))
    for model, res in m.sysid.items():
        figs[f"bode_{model}"] = plots.sysid_bode(res, out / f"sysid_bode_{model}.png", amplitudes=None if m.quick else (0.2, 0.4, 0.6))
        figs[f"maps_{model}"] = plots.sysid_maps(res, out / f"sysid_maps_{model}.png")
    write_csv(out / "static_stiffness.csv", [r.row() for r in m.static])
    write_csv(out / "steps.csv", [r.row() for res in m.steps.values() for r in res])
    write_csv(out / "sysid.csv", [r.row() for res in m.sysid.values() for r in res])
    write_csv(out / "dynamic_stiffness.csv", [r.row() for r in m.dynamic])
    write_csv(out / "closed_loop.csv", m.closed_loop)
    if m.stroke_demand:
        write_csv(out / "stroke_demand.csv", m.stroke_demand)
    if m.smaller:
        write_csv(out / "closed_loop_smaller.csv", m.smaller)
    write_csv(out / "linearization.csv", m.linear)

    physical_ok = all(r.passed.get("physical") is not False for r in rows)
    lines = [
        "# Validation report",
        "",
        f"Generated by `twin validate{' --quick' if m.quick else ''}` (twin {__version__}) on {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC "
        f"in {m.wall_time_s:.0f} s. Parameters: {_calibration_state()}.",
        "",
        f"**`physical` model: {'every row passes' if physical_ok else 'FAILS ' + ', '.join(r.key for r in rows if r.passed.get('physical') is False)}.** "
        "The `thesis` model (Eq. 3.25 as published) is shown for comparison; it does not set the exit code.",
        "",
        "| # | target (SPEC §3.4) | thesis | tolerance | twin `physical` | twin `thesis` |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for i, r in enumerate(rows, 1):
        lines.append(f"| {i} | {r.target} | {r.thesis} | {r.tolerance} | {r.cell('physical')} | {r.cell('thesis')} |")
    lines += ["", "## Why rows fail", ""]
    any_fail = False
    for i, r in enumerate(rows, 1):
        for model in MODELS:
            if r.passed.get(model) is False or (r.passed.get(model) is None and model in r.reasons):
                any_fail = True
                lines.append(f"* **{i}. {r.key}, `{model}`**: {r.reasons.get(model, '')}. {NOTES.get((r.key, model), '')}".rstrip())
    if not any_fail:
        lines.append("No row fails.")
    lines += _details(m, figs)
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


# Understood causes, shown under a failing row (the numbers beside them are measured each run).
NOTES: dict[tuple[str, str], str] = {
    ("static_closed", "thesis"): "The published Ab = 0.0042 m² with the isothermal gas of Eq. 3.25 gives half the measured stiffness (SPEC §3.4 estimate 12.6 kN/m).",
    ("step_wn", "thesis"): "The thesis model is isothermal with Ab = 0.0042 m² and l_c = -0.0093 m: its closed-valve stiffness is 12.6 kN/m, so it oscillates near 7.4 rad/s.",
    ("step_c", "thesis"): "Its closed-valve stiffness is half the rig's, so the same friction stops the carrier at different times.",
    ("sysid_wn_range", "thesis"): "With the published laminar conductance the spring and accumulator equalize in ~0.2 ms once Kcr > 0 (V > 4.4 V): every voltage acts as a fully open valve, wn = the open-valve 6.7 rad/s (README, Readings of the thesis).",
    ("sysid_wn_voltage", "thesis"): "The valve acts fully open at every voltage (laminar conductance), so the voltage hardly changes wn.",
    ("sysid_wn_amplitude", "thesis"): "A laminar (linear) conductance has no amplitude dependence; what remains is friction.",
    ("sysid_zeta_range", "thesis"): "The valve acts fully open (laminar conductance), leaving only the bag damping and friction.",
    ("closed_loop", "thesis"): "With the valve effectively open at every voltage the controller cannot add damping near the closed-valve resonance.",
    ("closed_loop", "physical"): ("Understood cause: too little damping near resonance at 1 in. Staying inside the +-2 in stroke at 11 rad/s needs "
                                  "|Xr/Xd| < 2, i.e. zeta >~ 0.25; the thesis's own fits give that (Appendix D: C = 1.2-1.5 kN s/m at 0.6-0.7 in, zeta ~ 0.3), "
                                  "the twin's reach less (table 'Damping coefficient against Appendix D'), and the relaxation-isolator bound above says why "
                                  "no valve opening can add much with these stiffnesses: the missing damping would have to come from losses that Table 5.2's "
                                  "closed-valve C, which calibrates the bag, does not show. Isolating at 14.1 rad/s needs an effective wn below "
                                  "14.1/sqrt(2) = 10 rad/s at 1 in; the twin's swept-sine fits at 7-8 V lie at or a few per cent below that, so the margin is a few "
                                  "per cent, and the air spring's hardening at +-2 in (+-24 % of its volume) uses it up."),
    ("step_c", "physical"): ("The settling-time reading (Eq. 5.23) of a decay with dry friction jumps by half periods as the carrier stops "
                             "one swing earlier or later."),
    ("sysid_coverage", "physical"): ("A sharp orifice conducts relatively less the larger the pressure swing (sqrt law), so at 0.5-0.7 in the "
                                     "spring stiffens towards the closed-valve value and the resonance is too lightly damped to stay inside the stroke."),
    ("sysid_wn_amplitude", "physical"): ("The calibrated valve path is nearly linear: its linear loss (valve.laminar_resistance) conducts in proportion "
                                         "to the pressure difference and carries most of the drop, so it has no amplitude dependence, and the rise of wn "
                                         "with amplitude can only come from the orifice part. An orifice share large enough for Fig. 4.11's rise (about "
                                         "+1.8 rad/s over 0.2-0.7 in) acts nearly shut at 0.6-0.7 in, where the twin's resonance, too lightly damped, then "
                                         "reaches the stops at points the thesis recorded (row 10): the same shortfall of large-amplitude damping as row 11, "
                                         "traded by the calibration against those stop hits."),
}


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    for r in rows:
        out.append("| " + " | ".join(_cell(x) for x in r) + " |")
    return out


def _cell(x: Any) -> str:
    if isinstance(x, float):
        return "-" if math.isnan(x) else f"{x:.4g}"
    return str(x)


def _details(m: Measurements, figs: dict[str, Path | None]) -> list[str]:
    def img(key: str, alt: str) -> list[str]:
        p = figs.get(key)
        return [f"![{alt}]({p.name})", ""] if p else []

    out = ["", "## Static stiffness (thesis §2.1.4, §2.2: Figs. 2.2-2.3, Table 2.3)", "",
           f"Carrier loaded with ±{stiffness.STATIC_LOAD:g} N sinusoidally, table held still; closed valve at a {stiffness.STATIC_PERIOD['closed']:g} s period, "
           f"open (9 V) at {stiffness.STATIC_PERIOD['open']:g} s. With the wall heat exchange (time constant tau) the in-phase polytropic index is "
           "n = 1 + (gamma - 1)(w tau)^2/(1 + (w tau)^2); the analytic column is Eqs. 2.13-2.18 with the model's own parameters at that n. "
           "`K load` is the thesis's measurement (applied load against Xr, inertia and dry friction regressed out), `K spring` the air-spring force's own slope.", ""]
    out += _table(["model", "valve", "n", "K load [N/m]", "K spring [N/m]", "analytic [N/m]", "adiabatic", "isothermal", "Table 2.3 Ke", "dAeff/dXr [m] (Fig. 2.2)", "friction [N]"],
                  [(r.model, r.valve, r.polytropic_index, r.k_load, r.k_spring, r.k_analytic, r.k_adiabatic, r.k_isothermal, r.thesis_measured,
                    f"{r.aeff_slope:.4f} ({r.thesis_slope:g})", r.friction_n) for r in m.static])
    out += [""] + img("static", "static stiffness")
    out += ["## Dynamic stiffness (thesis §2.3: Figs. 2.4-2.12)", "",
            "Kd = least-squares slope of the air-spring force against Xr over the last whole cycles of a base sine (the in-phase first harmonic). "
            "Runs that hit the bump stops are left out of the curves (the thesis could not record them). Closed valve is plotted at 4 V.", ""]
    out += img("loops", "force-deflection loops") + img("kd", "dynamic stiffness")
    dyn_ok = [r for r in m.dynamic if r.valid]
    if dyn_ok:
        drop = np.mean([_slope([(x.voltage, x.kd) for x in dyn_ok if x.amplitude_in == a and x.frequency == w and x.voltage > 0]) < 0
                        for a in {r.amplitude_in for r in dyn_ok} for w in {r.frequency for r in dyn_ok}
                        if len([x for x in dyn_ok if x.amplitude_in == a and x.frequency == w and x.voltage > 0]) >= 2])
        out += [f"Kd falls with voltage on {drop * 100:.0f} % of the (amplitude, frequency) curves (thesis conclusion 1); "
                f"{sum(not r.valid for r in m.dynamic)} of {len(m.dynamic)} runs hit the stops.", ""]
    out += ["## Swept-sine identification (thesis §4.2.2-4.2.3: Figs. 4.5-4.12, Eq. 4.5)", "",
            f"Drive: fade-in 2 s at 0.5 Hz, log sweep 0.5-6.5 Hz over {sysid.SweepDesign().sweep_time:g} s, fade-out 1 s, 3 s quiet; "
            "H = DFT(Xs)/DFT(Xd) of the achieved base motion; Eq. 4.5 fitted by least squares on log-magnitude and phase over 0.6-6 Hz. "
            "Points marked x hit the bump stops (the thesis aborted those tests); they are not fitted into the ranges.", ""]
    for model in m.sysid:
        out += [f"### `{model}` model", ""] + img(f"maps_{model}", f"wn and zeta maps, {model}") + img(f"bode_{model}", f"Bode plots, {model}")
        out += _table(["V", "A [in]", "wn [rad/s]", "zeta", "stop hits", "thesis recorded", "fit rms"],
                      [(r.voltage, r.amplitude_in, r.wn, r.zeta, r.bumpstop_hits, {True: "yes", False: "no", None: "not stated"}[T.thesis_measured(r.voltage, r.amplitude_in)], r.rms_log_error) for r in m.sysid[model]])
        out.append("")
    if "physical" in m.sysid:
        out += _damping_section(m.sysid["physical"], m.carrier_mass)
    out += ["## Linearization against the swept-sine fits", "",
            "`linearize()` (twin/analysis/linearize.py) at the operating point: the *tangent* model uses the valve path's slope at dP -> 0, where only its "
            "linear parts (the pipe's laminar friction, the valve passage's linear loss) limit it, so it overstates what the path passes at a real swing; the *equivalent* model uses the describing-function "
            "conductance at the pressure swing the swept-sine run had at its resonance. Both fitted with Eq. 4.5 over the same band.", ""]
    out += _table(["V", "A [in]", "sysid wn", "sysid zeta", "tangent wn", "tangent zeta", "equivalent wn", "equivalent zeta", "dP amplitude [kPa]", "sysid valid"],
                  [(r["voltage"], r["amplitude_in"], r["sysid_wn"], r["sysid_zeta"], r["tangent_wn"], r["tangent_zeta"], r["equivalent_wn"], r["equivalent_zeta"], r["dp_amplitude_kpa"], r["valid"]) for r in m.linear])
    out += ["", "## Closed-valve steps (thesis §5.1.4: Fig. 5.11, Table 5.2, Eqs. 5.23-5.25)", "",
            "20 ms raised-cosine base step, valve shut. T_p from mid-rise to the first maximum; t_s the last exit from ±2 % of the step height around the final value; "
            "C = 8/t_s, wn = sqrt((pi/T_p)^2 + (C/2)^2) exactly as the thesis read its Fig. 5.11. "
            f"Table 5.2's pairs all give pi/T_p = {T.DAMPED_FREQUENCY.value:.2f} rad/s: its wn falls with amplitude only through C.", ""]
    for model, res in m.steps.items():
        out += [f"`{model}`:", ""] + _table(["step [in]", "wn", "Table 5.2 wn", "C [1/s]", "Table 5.2 C", "t_s [s]", "T_p [s]", "pi/T_p"],
                                             [(r.amplitude_in, r.wn, r.thesis_wn, r.c, r.thesis_c, r.settling_time, r.peak_time, r.damped_frequency) for r in res]) + [""]
        out += img(f"steps_{model}", f"steps {model}")
    out += ["## Closed loop: 1 in sines (thesis §7.3.1, Fig. 7.23)", ""]
    if m.hybrid_missing:
        out += [f"Hybrid controller not available: {m.hybrid_missing}", ""]
    out += _table(["model", "controller", "w [rad/s]", "RMS Xd [in]", "RMS Xs [in]", "Xs/Xd", "stop hits", "mean V", "status"],
                  [(r["model"], r["controller"], r["frequency"], r["rms_xd_in"], r["rms_xs_in"], r["isolation_ratio"], r["bumpstop_hits"], r["valve_mean_v"], r["status"]) for r in m.closed_loop])
    out += [""] + img("closed_loop", "closed loop RMS")
    if m.stroke_demand:
        by = {(r["voltage"], r["frequency"]): r for r in m.stroke_demand}
        freqs = sorted({r["frequency"] for r in m.stroke_demand})
        volts = sorted({r["voltage"] for r in m.stroke_demand})
        header = ["valve"] + [h for w in freqs for h in (f"max abs(Xr) @ {w:g} rad/s [in]", f"Xs/Xd @ {w:g}")]
        out += ["### Stroke a 1 in sine needs (`physical` model, fixed voltages, stops and pressure interlocks removed)", "",
                "The same 1 in sines with the bump stops moved to +-6 in and the 125/120 psi interlocks lifted: how far the spring would travel "
                "at each fixed valve voltage. Above 2 in the real stops take it; 6 in or more means it reached even the moved stops. A diagnostic of row 11, not a rig test.", ""]
        out += _table(header, [(("shut" if v == 0 else f"{v:g} V"), *[x for w in freqs for x in (by[(v, w)]["max_abs_xr_in"], by[(v, w)]["isolation_ratio"])])
                               for v in volts]) + [""]
    if m.smaller:
        amps = " and ".join(f"{a:g}" for a in sorted({r["amplitude_in"] for r in m.smaller}))
        out += [f"### The same comparison at {amps} in (`physical` model)", "",
                "Row 11's runs with the amplitude inside the 0.2-0.7 in swept sines the valve path was calibrated on (real stops and interlocks). "
                "A diagnostic of row 11, not a thesis target: the thesis ran 1 in.", ""]
        out += _table(["A [in]", "controller", "w [rad/s]", "RMS Xd [in]", "RMS Xs [in]", "Xs/Xd", "max abs(Xr) [in]", "stop hits", "mean V", "status"],
                      [(r["amplitude_in"], r["controller"], r["frequency"], r["rms_xd_in"], r["rms_xs_in"], r["isolation_ratio"], r["max_abs_xr_in"],
                        r["bumpstop_hits"], r["valve_mean_v"], r["status"]) for r in m.smaller]) + [""]
        for a in sorted({r["amplitude_in"] for r in m.smaller}):
            ok, summary = closed_loop.verdict([r for r in m.smaller if r["amplitude_in"] == a], "physical")
            met = "all of row 11's criteria met" if ok else "not all of row 11's criteria met"
            out += [f"* {a:g} in: {summary} ({met})"]
        out += [""]
    return out


def _damping_section(results: Sequence, mass: float) -> list[str]:
    rows = damping_comparison(results, mass)
    out = ["### Damping coefficient against Appendix D (Eq. 7.2, Figs. 7.2-7.9), `physical` model", "",
           f"C = 2 zeta wn M (M = {mass:g} kg) of the fits above, at the three points per amplitude that Appendix D's ranges give "
           "(mapping 1's start, the peak where mapping 1 ends and mapping 2 starts, mapping 2's end at 8 V).", ""]
    out += _table(["A [in]", "V", "point", "thesis C [N s/m]", "twin C [N s/m]", "twin / thesis", "twin wn", "twin zeta", "twin run"],
                  [(r["amplitude_in"], r["voltage"], r["point"], r["thesis_c"], r["twin_c"], r["twin_c"] / r["thesis_c"], r["twin_wn"], r["twin_zeta"], r["state"]) for r in rows])
    peaks = {}
    for r in results:
        if r.valid:
            peaks[r.amplitude_in] = max(peaks.get(r.amplitude_in, 0.0), 2.0 * r.zeta * r.wn * mass)
    thesis_peak = {row.amplitude_in: row.c_max for row in APPENDIX_D[1]}
    if peaks:
        out += ["", "Largest C over the identified voltages, twin / thesis peak: "
                + ", ".join(f"{a:g} in {peaks[a]:.0f} / {thesis_peak[a]:.0f}" for a in sorted(peaks) if a in thesis_peak) + " N s/m. "
                + _ratio_summary(rows)]
    return out + [""]


def _ratio_summary(rows: list[dict[str, Any]]) -> str:
    def span(sel):
        q = [r["twin_c"] / r["thesis_c"] for r in rows if sel(r) and math.isfinite(r["twin_c"])]
        return f"{min(q):.2f}-{max(q):.2f}" if q else "-"

    return (f"Twin / thesis at the peaks: {span(lambda r: r['point'] == 'peak')}; at the ends of the ranges: "
            f"{span(lambda r: r['point'] != 'peak')}.")


def _slope(pts):
    if len(pts) < 2:
        return math.nan
    x, y = zip(*sorted(pts))
    return float(np.polyfit(x, y, 1)[0])


def run(out: Path = Path("validation"), quick: bool = False, workers: int | None = None, progress: bool | None = None,
        rig: dict | None = None) -> tuple[Path, list[Row], int]:
    """Measure, judge, write the report. Returns (report path, rows, exit code: 1 if a ``physical`` row fails)."""
    m = measure(quick, workers, progress, rig)
    rows = build_rows(m)
    path = write_report(out, m, rows)
    failed = any(r.passed.get("physical") is False for r in rows)
    return path, rows, 1 if failed else 0
