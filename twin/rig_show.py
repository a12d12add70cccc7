"""``twin rig show RIG``: a described rig's elements with their values and units, its trim, and a schematic.

Prints every element's keys in effect (those the description sets marked ``*``; the rest are the thesis part's
values), the trim at nominal height (:mod:`twin.rig.description.trim`), and writes to ``out``:

``schematic.png``
    left, the pneumatic network: springs, volumes, supplies and the atmosphere as chambers, each pipe and valve
    as a line between two of them (a valve drawn as a bow tie), labelled with the trim pressures; right, the
    mechanical layout seen from above: the carrier's footprint, its centre of mass, the posts and the springs.
``rig.json``
    the same numbers: every element's values (SI) and the trim.
``rig.xml``
    the rig's MJCF (:mod:`twin.rig.description.mjcf`), at rest at the trim in its ``home`` keyframe; it loads in
    plain MuJoCo (``python -m mujoco.viewer --mjcf rig.xml``).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from .rig.description import Described, load_description
from .rig.description.mjcf import mjcf
from .rig.description.network import ELEMENT_TABLES
from .rig.description.trim import Trim, trim
from .scenario.overrides import apply_overrides
from .util.atomic import save_figure, write_text
from .util.errors import ScenarioError, line
from .util.schema import KeyedError
from .util.units import PSI


def _unit(model: type[BaseModel], name: str) -> str:
    extra = model.model_fields[name].json_schema_extra
    return str(extra.get("unit", "")) if isinstance(extra, dict) else ""


def _shown(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return "solved" if value is None else str(value)


def element_rows(described: Described) -> list[tuple[str, str, str, str, bool]]:
    """``(element, key, value, unit, set by the description)`` of every key in effect, in the description's order."""
    d = described.description
    rows: list[tuple[str, str, str, str, bool]] = []

    def add(prefix: str, element: BaseModel) -> None:
        for name in type(element).model_fields:
            rows.append((prefix, name, _shown(getattr(element, name)), _unit(type(element), name), name in element.model_fields_set))

    add("carrier", d.carrier)
    for table in ELEMENT_TABLES:
        for name, element in getattr(d, table).items():
            add(f"{table}.{name}", element)
    for group in ("gas", "thermal", "sensors"):
        add(group, getattr(d, group))
    return rows


def report(described: Described, t: Trim) -> str:
    """The printed sheet: title, elements, trim."""
    d = described.description
    out = [f"rig {described.name}: {d.meta.title or '(untitled)'}", f"  from {described.path}"]
    if d.meta.source:
        out.append(f"  source: {d.meta.source}")
    out.append(f"  carrier: {d.carrier.mass:g} kg, {d.carrier.dof}; {len(d.posts)} post(s), {len(d.springs)} spring(s), {len(d.volumes)} volume(s)")
    out.append("")
    width = max(len(f"{e}.{k}") for e, k, *_ in element_rows(described))
    out.append(f"  {'key':<{width}}  {'value':>24}  unit   (* set by the description; the rest: the thesis part's values)")
    for element, key, value, unit, is_set in element_rows(described):
        out.append(f"  {element + '.' + key:<{width}}  {value:>24}  {unit:<6} {'*' if is_set else ''}".rstrip())
    pa = d.gas.ambient_pressure
    out += ["", "  trim at nominal height:"]
    for name, s in t.springs.items():
        out.append(
            f"    springs.{name}: carries {s.load:8.1f} N at {(s.pressure - pa) / 1e3:7.1f} kPa gauge "
            f"({(s.pressure - pa) / PSI:5.1f} psig), {s.mass * 1e3:.2f} g of air in {s.volume * 1e3:.3g} L"
        )
    for name, p in t.volumes.items():
        out.append(f"    volumes.{name}: starts at {(p - pa) / 1e3:7.1f} kPa gauge ({(p - pa) / PSI:5.1f} psig)")
    out += [f"    note: {note}" for note in t.notes]
    return "\n".join(out)


def _chamber_places(described: Described) -> dict[str, tuple[float, float]]:
    """Where the schematic draws each chamber, in layout units: springs where they sit on the footprint (scaled to
    +-2.2 in x, +-1.7 in y), a volume outward of the spring it is joined to (below, for springs on one line)."""
    d, net = described.description, described.network
    xs = [s.position[0] for s in d.springs.values()]
    ys = [s.position[1] for s in d.springs.values()]
    sx, sy = max(map(abs, xs)) or 1.0, max(map(abs, ys)) or 1.0
    places = {name: (2.2 * s.position[0] / sx, 1.7 * s.position[1] / sy) for name, s in d.springs.items()}
    on_a_line = all(abs(y) < 1e-9 for y in ys)
    pending = list(d.volumes)
    for _ in range(len(pending) + 1):
        for name in list(pending):
            ends = [end for p in net.paths_at(name) for end in p.ends if end != name]
            near = [places[end] for end in ends if end in d.springs] or [places[end] for end in ends if end in places]
            if not near:
                continue
            cx, cy = sum(p[0] for p in near) / len(near), sum(p[1] for p in near) / len(near)
            r = math.hypot(cx, cy)
            ux, uy = (0.0, -1.0) if on_a_line or len(near) > 1 else ((cx / r, cy / r) if r > 1e-9 else (1.0, 0.0))
            places[name] = (cx + 2.0 * ux, cy + 1.5 * uy)
            pending.remove(name)
    for i, name in enumerate(pending):  # joined only to supplies or the atmosphere
        places[name] = (-1.5 + 1.2 * i, -2.4)
    top = max(y for _, y in places.values()) + 1.0
    for i, name in enumerate(d.supplies):
        places[name] = (-2.2 + 1.2 * i, top)
    places["atmosphere"] = (2.2, top)
    return places


def draw(described: Described, t: Trim, path: Path) -> Path:
    """``schematic.png`` (module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch, Rectangle

    d, net = described.description, described.network
    pa = d.gas.ambient_pressure
    places = _chamber_places(described)
    used = {end for p in net.paths for end in p.ends} | set(d.springs) | set(d.volumes) | set(d.supplies)
    fig, (ax, mech) = plt.subplots(1, 2, figsize=(14, 6.5), gridspec_kw={"width_ratios": [1.4, 1]})
    fig.suptitle(f"rig {described.name}: {d.meta.title or ''}", fontsize=12)
    width, height = 0.8, 0.28  # half sizes of a chamber's box, layout units
    for name, (x, y) in places.items():
        if name not in used:
            continue
        kind = net.chambers[name]
        label, colour = name, "#dddddd"
        if kind == "springs":
            colour, label = "#f2c6a0", f"{name}\nspring {(t.springs[name].pressure - pa) / PSI:.1f} psig"
        elif kind == "volumes":
            v = d.volumes[name]
            piston = (
                f"\npiston {v.piston_area * 1e4:.0f} cm^2, +-{v.piston_stroke * 1e3:.0f} mm (+-{v.piston_area * v.piston_stroke * 1e3:.3g} L)"
                if v.is_piston
                else ""
            )
            colour, label = "#b9d4ee", f"{name}\n{v.volume * 1e3:.3g} L, {(t.volumes[name] - pa) / PSI:.1f} psig{piston}"
        elif kind == "supplies":
            colour, label = "#c8e6c0", f"{name}\nsupply {(d.supplies[name].pressure - pa) / PSI:.1f} psig"
        else:
            label = "atmosphere"
        ax.add_patch(FancyBboxPatch((x - width, y - height), 2 * width, 2 * height, boxstyle="round,pad=0.02", fc=colour, ec="black", zorder=2))
        ax.text(x, y, label, ha="center", va="center", fontsize=7.5, zorder=3)
    for p in net.paths:
        (x0, y0), (x1, y1) = places[p.ends[0]], places[p.ends[1]]
        ax.plot([x0, x1], [y0, y1], color="#555555", lw=2.2 if p.pipe else 1.2, zorder=1)
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        text = p.name if p.pipe else ""
        if p.pipe:
            pipe = d.pipes[p.pipe]
            text = f"{p.name}: {pipe.length:.3g} m x {pipe.diameter * 1e3:.3g} mm"
        if p.valve:
            ax.plot([mx], [my], marker=(3, 0, 90), ms=11, color="#c07a10", zorder=3)
            ax.plot([mx], [my], marker=(3, 0, -90), ms=11, color="#c07a10", zorder=3)
            label = f"{p.name if p.role in ('fill', 'exhaust') else p.valve} ({d.valves[p.valve].kind})"
            text = f"{text}\n{label}" if text else label
        ax.annotate(text, (mx, my), xytext=(8, 0), textcoords="offset points", ha="left", va="center", fontsize=6.5, color="#333333")
    shown = [places[name] for name in used]
    ax.set_xlim(min(-2.6, min(x for x, _ in shown) - 0.9), max(2.6, max(x for x, _ in shown) + 0.9))
    ax.set_ylim(min(-2.2, min(y for _, y in shown) - 0.6), max(1.0, max(y for _, y in shown) + 0.6))
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("pneumatic network (pressures at trim, gauge)", fontsize=10)

    lx, ly = d.carrier.size[0], d.carrier.size[1]
    mech.add_patch(Rectangle((-lx / 2, -ly / 2), lx, ly, fc="#eeeeee", ec="black", lw=1.2))
    for name, post in d.posts.items():
        px, py = post.position
        mech.add_patch(Rectangle((px - 0.09, py - 0.09), 0.18, 0.18, fc="none", ec="#2a5db0", lw=1.5, ls="--"))
        mech.annotate(f"post {name}", (px, py - 0.09), xytext=(0, -11), textcoords="offset points", ha="center", fontsize=7, color="#2a5db0")
    for name, s in d.springs.items():
        sx, sy = s.position
        radius = math.sqrt(s.aeff0 / math.pi)
        mech.add_patch(plt.Circle((sx, sy), max(radius, 0.03), fc="#f2c6a0", ec="black"))
        mech.annotate(f"{name}\n{t.springs[name].load:.0f} N", (sx, sy), xytext=(0, 16), textcoords="offset points", ha="center", fontsize=7)
    mech.plot([0], [0], marker="P", ms=10, color="black")
    mech.annotate(f"centre of mass\n{d.carrier.mass:g} kg", (0, 0), xytext=(8, -18), textcoords="offset points", fontsize=7)
    mech.set_xlabel("x, forward [m]")
    mech.set_ylabel("y, left [m]")
    mech.set_aspect("equal")
    pad = 0.25 * max(lx, ly)
    mech.set_xlim(-lx / 2 - pad, lx / 2 + pad)
    mech.set_ylim(-ly / 2 - pad, ly / 2 + pad)
    mech.grid(alpha=0.3)
    mech.set_title(f"mechanical layout from above ({d.carrier.dof}); loads at trim", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def describe(described: Described, t: Trim) -> dict[str, Any]:
    """``rig.json``: the elements' values (SI) and the trim."""
    d = described.description
    return {
        "rig": described.name,
        "path": str(described.path),
        "description": d.model_dump(mode="json"),
        "trim": {
            "springs": {name: vars(s) for name, s in t.springs.items()},
            "volumes_pa": t.volumes,
            "notes": list(t.notes),
        },
    }


def _checked(ref: str, changes: list[str]) -> tuple[Described, Trim]:
    """Description ``ref`` with ``changes`` (``--set`` items on its keys) and its trim; ScenarioError, one line, if it is not a rig."""
    try:
        described = load_description(ref, changes=apply_overrides({}, changes))
    except KeyedError as err:
        raise ScenarioError(f"rig {ref!r}: {err.message}") from None
    try:
        return described, trim(described)
    except KeyedError as err:
        raise ScenarioError(line(str(described.path), err.key, err.message, None)) from None


def looks_like_description(path: Path) -> bool:
    """Whether ``path`` is a rig description (a TOML file with ``[springs]`` and no ``[excitation]``) rather than a scenario."""
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, ValueError, RecursionError):
        return False  # the scenario loader says what is wrong with it
    return isinstance(raw.get("springs"), dict) and "excitation" not in raw


def checked_description(ref: str, changes: list[str]) -> str:
    """``twin check`` of a description: what it holds, in a few words; ScenarioError if it is not a rig."""
    described, _ = _checked(ref, changes)
    d = described.description
    return f"rig description: {len(d.posts)} post(s), {len(d.springs)} spring(s), {len(d.volumes)} volume(s), {len(described.network.paths)} path(s), {d.carrier.dof}"


def show(ref: str, out: Path | None = None, changes: list[str] | None = None) -> tuple[str, Path]:
    """Load, trim, print and draw rig ``ref`` into ``out`` (default ``runs/rig-<name>``); returns the sheet and the folder."""
    described, t = _checked(ref, changes or [])
    folder = out if out is not None else Path("runs") / f"rig-{described.name}"
    folder.mkdir(parents=True, exist_ok=True)
    draw(described, t, folder / "schematic.png")
    write_text(folder / "rig.json", json.dumps(describe(described, t), indent=2) + "\n")
    write_text(folder / "rig.xml", mjcf(described, t=t))
    return report(described, t), folder
