"""A description's pneumatic network: chambers (the only states) joined by flow paths, checked for sense.

Chambers are the springs, the volumes, the supplies and the atmosphere; a path is a pipe (with the valve inline
in it, if it names one) or a valve joined straight to two chambers. Every junction is a chamber, so no node of
the network is without volume (the "dead node" the anchors' users trip over most). :func:`network` refuses, in
one line naming the element and its key, what cannot be a rig: two pneumatic elements with one name, a pipe or valve
ending at something that is not a chamber (a dangling pipe), a path joining a chamber to itself, a valve that
sits in two pipes or in none and joins nothing, a volume or supply joined to nothing, a spring on no post, a post
under no spring, and springs placed so the carrier could not stand on them for its degrees of freedom.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...util.schema import KeyedError
from .schema import ATMOSPHERE, RigDescription

ELEMENT_TABLES = ("posts", "springs", "volumes", "pipes", "valves", "supplies")
"""The description's tables of named elements, in the order error messages and ``twin rig show`` list them."""
CHAMBER_TABLES = ("springs", "volumes", "supplies")


@dataclass(frozen=True)
class FlowPath:
    """One restriction between two chambers: a pipe with its inline valve (either may be absent, not both).

    ``role``: how the valve's opening is set: ``valve`` (commanded: proportional or on/off), ``check`` (by the
    pressure difference from ``ends[0]`` to ``ends[1]``), ``fill`` or ``exhaust`` (a levelling valve's two ways:
    supply to spring, spring to exhaust, by the spring's height)."""

    name: str
    ends: tuple[str, str]
    pipe: str | None
    valve: str | None
    role: str = "valve"


@dataclass(frozen=True)
class Network:
    """The chambers by name with their table (``springs``, ``volumes``, ``supplies``, ``atmosphere``), the paths, each spring's post."""

    chambers: dict[str, str]
    paths: tuple[FlowPath, ...]
    posts_of: dict[str, str]

    def paths_at(self, chamber: str) -> tuple[FlowPath, ...]:
        """The paths with an end at ``chamber``."""
        return tuple(p for p in self.paths if chamber in p.ends)


def network(d: RigDescription) -> Network:
    """The checked network of ``d``; :class:`~twin.util.schema.KeyedError` (key relative to the description) if it is not a rig."""
    owner: dict[str, str] = {}
    for table in ELEMENT_TABLES[1:]:  # the pneumatic elements share one name space; a post may share its corner's name
        for name in getattr(d, table):
            if name == ATMOSPHERE:
                raise KeyedError(f"{table}.{name}", f"'{ATMOSPHERE}' is the ambient air every rig has; give the element another name")
            if name in owner:
                raise KeyedError(f"{table}.{name}", f"the name {name!r} is also {owner[name]}.{name}: every element needs its own name")
            owner[name] = table
    chambers = {name: table for table in CHAMBER_TABLES for name in getattr(d, table)}
    chambers[ATMOSPHERE] = "atmosphere"

    def chamber(key: str, name: str) -> str:
        if name in chambers:
            return name
        what = f"{name!r} is a {owner[name][:-1]}" if name in owner else f"there is no element named {name!r}"
        hint = " (a valve inside a pipe is named by the pipe's 'valve' key)" if owner.get(name) == "valves" else ""
        raise KeyedError(key, f"expected a spring, volume, supply or '{ATMOSPHERE}' at each end; {what}{hint}")

    paths: list[FlowPath] = []
    inline: dict[str, str] = {}
    for name, pipe in d.pipes.items():
        ends = (chamber(f"pipes.{name}.between", pipe.between[0]), chamber(f"pipes.{name}.between", pipe.between[1]))
        role = "valve"
        if pipe.valve:
            if pipe.valve not in d.valves:
                raise KeyedError(
                    f"pipes.{name}.valve", f"expected the name of a valve ({', '.join(d.valves) or 'the rig has none'}), got {pipe.valve!r}"
                )
            if pipe.valve in inline:
                raise KeyedError(f"pipes.{name}.valve", f"valve {pipe.valve!r} already sits in pipe {inline[pipe.valve]!r}; a valve sits in one pipe")
            valve = d.valves[pipe.valve]
            if valve.kind == "levelling":
                raise KeyedError(
                    f"pipes.{name}.valve", f"{pipe.valve!r} is a levelling valve, joined by its spring, supply and exhaust, not inline in a pipe"
                )
            if valve.between is not None:
                raise KeyedError(f"valves.{pipe.valve}.between", f"the valve sits in pipe {name!r}, which gives its ends; remove 'between'")
            inline[pipe.valve] = name
            role = "check" if valve.kind == "check" else "valve"
        paths.append(FlowPath(name, ends, name, pipe.valve or None, role))
    for name, valve in d.valves.items():
        if name in inline:
            continue
        if valve.kind == "levelling":
            if valve.spring not in d.springs:
                raise KeyedError(f"valves.{name}.spring", f"expected the name of a spring ({', '.join(d.springs)}), got {valve.spring!r}")
            supply, exhaust = chamber(f"valves.{name}.supply", valve.supply), chamber(f"valves.{name}.exhaust", valve.exhaust)
            paths.append(FlowPath(f"{name}_fill", (supply, valve.spring), None, name, "fill"))
            paths.append(FlowPath(f"{name}_exhaust", (valve.spring, exhaust), None, name, "exhaust"))
            continue
        if valve.between is None:
            raise KeyedError(
                f"valves.{name}", "connected to nothing: expected between = [a, b] (two chambers) or a pipe that names it in its 'valve' key"
            )
        ends = (chamber(f"valves.{name}.between", valve.between[0]), chamber(f"valves.{name}.between", valve.between[1]))
        paths.append(FlowPath(name, ends, None, name, "check" if valve.kind == "check" else "valve"))
    for path in paths:
        if path.role in ("fill", "exhaust"):
            where = f"valves.{path.valve}.{'supply' if path.role == 'fill' else 'exhaust'}"
        else:
            where = f"{'pipes' if path.pipe else 'valves'}.{path.name}.between"
        if path.ends[0] == path.ends[1]:
            raise KeyedError(where, f"joins {path.ends[0]!r} to itself; expected two different chambers")
        if all(chambers[end] in ("supplies", "atmosphere") for end in path.ends):
            raise KeyedError(where, f"joins {path.ends[0]!r} to {path.ends[1]!r}: two fixed pressures, it would only vent air")
    joined = {end for path in paths for end in path.ends}
    for table in ("volumes", "supplies"):
        for name in getattr(d, table):
            if name not in joined:
                raise KeyedError(f"{table}.{name}", "connected to nothing: no pipe or valve has it in its 'between'")
    for name in d.instruments:
        measured(d, name)
    return Network(chambers, tuple(paths), _posts_of(d))


def measured(d: RigDescription, name: str) -> tuple[str, str]:
    """``(table, element)`` instrument ``name`` measures: its ``on``, a name or ``<table>.<name>`` (``posts.rear``, where a
    spring and a post share a name); KeyedError naming ``instruments.<name>.on`` if there is no such element or it is ambiguous."""
    instrument = d.instruments[name]
    allowed = ("springs", "posts") if instrument.kind == "position" else ("springs", "volumes")
    table, _, element = instrument.on.rpartition(".")
    tables = [table] if table in allowed and element in getattr(d, table) else ([] if table else [t for t in allowed if element in getattr(d, t)])
    key = f"instruments.{name}.on"
    if not tables:
        what = "a spring or a post" if instrument.kind == "position" else "a spring or a volume"
        raise KeyedError(key, f"a {instrument.kind} transducer measures {what}; there is none named {instrument.on!r}")
    if len(tables) > 1:
        raise KeyedError(key, f"{element!r} is a spring and a post: write {tables[0]}.{element} or {tables[1]}.{element}")
    return tables[0], element


def _posts_of(d: RigDescription) -> dict[str, str]:
    """Each spring's post, checked: every spring on a post, every post under a spring, the carrier able to stand."""
    posts = list(d.posts)
    out: dict[str, str] = {}
    for name, spring in d.springs.items():
        if not spring.post and len(posts) > 1:
            raise KeyedError(f"springs.{name}.post", f"expected the post the spring stands on, one of {', '.join(posts)} (the rig has {len(posts)})")
        post = spring.post or posts[0]
        if post not in d.posts:
            raise KeyedError(f"springs.{name}.post", f"expected one of the posts {', '.join(posts)}, got {post!r}")
        out[name] = post
    for post in posts:
        if post not in out.values():
            raise KeyedError(f"posts.{post}", "no spring stands on it: expected a spring whose 'post' names it")
    xs = {round(s.position[0], 9) for s in d.springs.values()}
    points = [(s.position[0], s.position[1]) for s in d.springs.values()]
    if d.carrier.dof != "heave" and len(xs) < 2:
        raise KeyedError("carrier.dof", f"{d.carrier.dof} needs springs at two different x positions at least, or the carrier tips in pitch")
    if d.carrier.dof == "heave_pitch_roll" and not _spans_a_plane(points):
        raise KeyedError("carrier.dof", "heave_pitch_roll needs three springs not on one line at least, or the carrier tips")
    return out


def _spans_a_plane(points: list[tuple[float, float]]) -> bool:
    (x0, y0), rest = points[0], points[1:]
    return any(abs((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)) > 1e-9 for i, (x1, y1) in enumerate(rest) for x2, y2 in rest[i + 1 :])


def pipe_shares(d: RigDescription, net: Network) -> dict[str, float]:
    """Each chamber's share of the pipes' volume [m^3]: a pipe's ``valve_position`` of it at ``between[0]``, the rest at
    ``between[1]`` (a share at a supply or the atmosphere is lost in its fixed pressure)."""
    import math

    share = dict.fromkeys(net.chambers, 0.0)
    for path in net.paths:
        if path.pipe is None:
            continue
        pipe = d.pipes[path.pipe]
        volume = math.pi / 4 * pipe.diameter**2 * pipe.length  # RigParams.pipe_volume
        share[path.ends[0]] += pipe.valve_position * volume
        share[path.ends[1]] += (1.0 - pipe.valve_position) * volume
    return share
