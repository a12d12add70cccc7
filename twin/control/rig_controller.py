"""The controller interface of a described rig: transducer readings by name in, one command per actuator by name out.

A :class:`RigController` runs at its own sample rate, like :class:`~twin.control.base.Controller`, on a rig with any
number of springs, valves and posts. At every control sample the run refills one :class:`Readings` (built once per
run: no mapping is made per sample) with every transducer's reading in SI -- a position transducer's in metres
from its nominal position, a pressure transducer's gauge pressure in pascals -- through the same noise and A/D as
the single-spring rig's, and calls :meth:`RigController.update`, which returns one command per name of
:attr:`RigController.commands` (valve driver voltages [V], zero-order hold until the next sample). A commanded
valve the controller does not name stays shut (0 V).

Before the run :meth:`RigController.bind` hands the law a :class:`RigView` of the rig (its springs with their
positions, loads, transducers and valves); then :func:`check_binding` refuses, in one line naming the
controller key, an input that is no transducer of the rig or a command that is no actuator of it.

Two adapters make every single-spring law (:class:`~twin.control.base.Controller`) a rig controller:
:class:`SpringLaw` runs one on the spring of a single-spring rig, unchanged (its readings are its spring's
``xs``, ``xd`` and ``ps_gauge``, its voltage its spring's valve); :class:`Decentralized` runs one instance per
spring, each on its own spring's readings, commanding that spring's valve.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .base import Controller


class BindingError(ValueError):
    """A rig controller that does not fit the rig it is to run on; ``key`` is the scenario key to blame."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key, self.message = key, message


@dataclass(frozen=True)
class SpringUnit:
    """One air spring as a controller sees it.

    ``position``: where it acts on the carrier, ``(x, y)`` [m] from the carrier's centre of mass, x forward, y left;
    ``load``: the static load it carries at trim [N]; the names of the transducers reading the carrier above it
    (``xs``), its post's table (``xd``) and its gauge pressure (``p``), and of the commanded valve on its path
    (``valve``), each None where the rig has none (or, for the valve, more than one)."""

    name: str
    position: tuple[float, float]
    load: float
    xs: str | None
    xd: str | None
    p: str | None
    valve: str | None


@dataclass(frozen=True)
class RigView:
    """What a rig controller may know of its rig: the carrier's freedoms (``heave``, ``heave_pitch``,
    ``heave_pitch_roll``) and mass [kg], the transducers and actuators by name, the springs in the description's order."""

    name: str
    dof: str
    mass: float
    transducers: tuple[str, ...]
    actuators: tuple[str, ...]
    units: tuple[SpringUnit, ...]


class Readings(Mapping[str, float]):
    """One control sample's readings of the transducers a law reads (its :attr:`RigController.inputs`) by name [m; Pa gauge], read-only: ``readings["xs_front_left"]``.

    :attr:`array` holds them in the order of :attr:`names`; the run refills it in place at every sample, so a
    law may keep :meth:`index` positions and read ``readings.array`` (a NumPy array) directly."""

    __slots__ = ("_index", "array", "names")

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.array = np.zeros(len(self.names))

    def __getitem__(self, name: str) -> float:
        return float(self.array[self._index[name]])

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """The position of transducer ``name`` in :attr:`array`."""
        return self._index[name]


class RigController(ABC):
    """A controller of a described rig's actuators, on its transducers' readings: the public interface for many valves.

    A subclass calls ``super().__init__(rate)``, sets :attr:`inputs` and :attr:`commands` (as class attributes, in
    ``__init__`` or in :meth:`bind`) and implements :meth:`update`. Timing, zero-order hold, the signals and the
    error handling are those of :class:`~twin.control.base.Controller`: an :meth:`update` that raises or returns
    anything but one finite number per command ends the run with ``controller_error``.
    """

    name: str = ""
    signals: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    """The transducers read (names of the rig's instruments, e.g. ``xs_front_left``); checked before the run."""
    commands: tuple[str, ...] = ()
    """The actuators commanded (valve names), in the order :meth:`update` returns their commands; checked before the run."""

    def __init__(self, rate: float) -> None:
        self.rate = rate  # Hz
        self.dt = 1.0 / rate

    def bind(self, rig: RigView) -> None:  # noqa: B027 - an optional hook: a law with fixed names need not override it
        """Called once before the run with the rig it runs on; a law that takes its inputs and commands from the rig sets them here."""

    def reset(self) -> None:  # noqa: B027 - an optional hook
        """Clear internal state; called before each run."""

    @abstractmethod
    def update(self, t: float, readings: Readings) -> Sequence[float]:
        """The commands at the sample at time ``t`` [s]: one voltage [V] per name of :attr:`commands`, in that order."""

    def outputs(self) -> tuple[float, ...]:
        """Current values of :attr:`signals`, in SI units."""
        return ()


def check_binding(controller: RigController, rig: RigView) -> None:
    """:class:`BindingError` if ``controller`` reads a transducer or commands an actuator ``rig`` does not have, or names one twice."""
    for what, names, known in (("inputs", controller.inputs, rig.transducers), ("commands", controller.commands, rig.actuators)):
        kind = "transducer" if what == "inputs" else "actuator"
        for name in names:
            if name not in known:
                raise BindingError(
                    "controller",
                    f"{type(controller).__name__}.{what} names {name!r}, which is no {kind} of rig {rig.name!r} (its {kind}s: {', '.join(known) or 'none'})",
                )
        doubled = sorted({n for n in names if list(names).count(n) > 1})
        if doubled:
            raise BindingError("controller", f"{type(controller).__name__}.{what} names {doubled[0]!r} twice")
    if len(controller.signals) != len(set(controller.signals)):
        raise BindingError("controller", f"{type(controller).__name__}.signals names a signal twice")


def command_volts(value: object, actuator: str) -> float:
    """``value`` (a command ``update`` returned: volts, or a piston's metres) as a float; ValueError naming ``actuator`` if it is not a finite real number."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        volts = float(value)
        if math.isfinite(volts):
            return volts
    raise ValueError(f"update returned {value!r} for {actuator}, expected a finite number (volts for a valve, metres for a piston)")


def _unit_inputs(unit: SpringUnit, key: str) -> tuple[str, str, str, str]:
    """``unit``'s ``xs``, ``xd`` and pressure transducers and its valve; BindingError naming ``key`` for the first it lacks."""
    for what, name in (("a position transducer above it", unit.xs), ("one on its post", unit.xd), ("a pressure transducer", unit.p)):
        if name is None:
            raise BindingError(key, f"spring {unit.name!r} has no {what}: a single-spring law reads xs, xd and the spring's gauge pressure")
    if unit.valve is None:
        raise BindingError(key, f"spring {unit.name!r} has not exactly one commanded valve on its paths: a single-spring law commands one")
    assert unit.xs is not None and unit.xd is not None and unit.p is not None
    return unit.xs, unit.xd, unit.p, unit.valve


class SpringLaw(RigController):
    """A single-spring :class:`~twin.control.base.Controller` on the one spring of a single-spring rig, unchanged: its
    ``update(t, xs, xd, ps_gauge)`` gets that spring's readings and its voltage drives that spring's valve."""

    def __init__(self, law: Controller) -> None:
        super().__init__(law.rate)
        self.law = law
        self.name, self.signals = law.name, law.signals

    def bind(self, rig: RigView) -> None:
        if len(rig.units) != 1:
            raise BindingError(
                "controller", f"rig {rig.name!r} has {len(rig.units)} springs: run a single-spring law on each with type = 'decentralized'"
            )
        xs, xd, p, valve = _unit_inputs(rig.units[0], "controller")
        self.inputs, self.commands = (xs, xd, p), (valve,)

    def reset(self) -> None:
        self.law.reset()

    def update(self, t: float, readings: Readings) -> Sequence[float]:
        v = readings.array
        return (self.law.update(t, float(v[0]), float(v[1]), float(v[2])),)

    def outputs(self) -> tuple[float, ...]:
        return self.law.outputs()

    def close(self) -> None:
        close = getattr(self.law, "close", None)
        if close is not None:
            close()


class Decentralized(RigController):
    """One single-spring law per spring (``laws``: spring name -> its instance), each on its own spring's ``xs``,
    ``xd`` and gauge pressure, commanding its own spring's valve. A law's signals are ``<spring>_<signal>``."""

    name = "decentralized"

    def __init__(self, rate: float, laws: Mapping[str, Controller]) -> None:
        super().__init__(rate)
        self.laws = dict(laws)
        self._calls: list[tuple[object, int, int, int]] = []

    def bind(self, rig: RigView) -> None:
        units = {u.name: u for u in rig.units}
        unknown = sorted(set(self.laws) - set(units))
        if unknown:
            raise BindingError(f"controller.springs.{unknown[0]}", f"rig {rig.name!r} has no spring {unknown[0]!r} (its springs: {', '.join(units)})")
        inputs: list[str] = []
        commands: list[str] = []
        for name in self.laws:
            xs, xd, p, valve = _unit_inputs(units[name], "controller")
            if valve in commands:
                raise BindingError("controller", f"springs {name!r} and another share the valve {valve!r}: one law per valve")
            inputs += [i for i in (xs, xd, p) if i not in inputs]
            commands.append(valve)
        self.inputs, self.commands = tuple(inputs), tuple(commands)
        self._calls = [
            (law.update, inputs.index(units[name].xs), inputs.index(units[name].xd), inputs.index(units[name].p))  # type: ignore[arg-type]
            for name, law in self.laws.items()
        ]
        self.signals = tuple(f"{name}_{signal}" for name, law in self.laws.items() for signal in law.signals)

    def reset(self) -> None:
        for law in self.laws.values():
            law.reset()

    def update(self, t: float, readings: Readings) -> Sequence[float]:
        v = readings.array
        return [update(t, float(v[i]), float(v[j]), float(v[k])) for update, i, j, k in self._calls]  # type: ignore[operator]

    def outputs(self) -> tuple[float, ...]:
        return tuple(x for law in self.laws.values() for x in law.outputs())
