"""The commanded base motion of a loaded scenario (:class:`Command`, block by block), and the load-time check that its inputs exist.

The command is generated with NumPy's floating-point warnings silenced: a command that overflows is refused in
one line (:func:`command_signal`), never announced by a screenful of ``RuntimeWarning``.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..control import DecentralizedConfig, PythonConfig
from ..control.plugins import PluginError, si_params
from ..control.rig_controller import RigController
from ..excitation import RideFileError, RideFileExcitation
from ..excitation.base import BLOCK
from ..util.units import INCH
from .model import LoadedScenario


def check_inputs(loaded: LoadedScenario) -> None:
    """Checks that need the file system (e.g. that a ride file exists and covers the run, that a plugin controller loads and builds)."""
    ctrl = loaded.scenario.controller
    if isinstance(ctrl, PythonConfig):
        try:
            built = ctrl.build(loaded.base_dir)
        except PluginError as err:
            raise loaded.error(err.key, err.message) from None
        loaded.plugin_params["controller"] = si_params(type(built), ctrl.params)
        if isinstance(built, RigController) and not loaded.is_network:
            raise loaded.error(
                "controller.class",
                f"{type(built).__name__} is a RigController (readings and commands by name): it runs on a network rig (rig.description); "
                "on the single-spring rig subclass twin.control.Controller",
            )
    elif isinstance(ctrl, DecentralizedConfig) and isinstance(ctrl.law, PythonConfig):
        try:
            built = ctrl.law.build(loaded.base_dir)
        except PluginError as err:
            raise loaded.error(err.key.replace("controller.", "controller.law.", 1), err.message) from None
        loaded.plugin_params["controller.law"] = si_params(type(built), ctrl.law.params)
        if isinstance(built, RigController):
            raise loaded.error(
                "controller.law.class",
                f"{type(built).__name__} is a RigController: it runs by itself (type = 'python'); decentralized runs a single-spring "
                "Controller per spring",
            )
    tables = [("excitation", loaded.scenario.excitation)] + [(f"excitations.{post}", ex) for post, ex in loaded.scenario.excitations.items()]
    for key, ex in tables:
        if not isinstance(ex, RideFileExcitation):
            continue
        path = Path(ex.path)
        if not path.is_absolute():
            path = loaded.base_dir / path
        try:
            is_file = path.is_file()
        except (OSError, ValueError):  # a name too long for the file system, a NUL character
            is_file = False
        if not is_file:
            raise loaded.error(
                f"{key}.path", f"expected a ride file (CSV time,displacement; relative paths start at the scenario's folder), {path} not found"
            )
        t = np.array([0.0, loaded.scenario.duration])
        try:
            with np.errstate(all="ignore"):
                ex._generate(t, loaded.scenario.seed, loaded.base_dir)
        except RideFileError as err:
            raise loaded.error(f"{key}.path", str(err)) from None


def command_signal(
    loaded: LoadedScenario, t: np.ndarray, stroke: tuple[float, str] | None = None, track: int = 0, post: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Commanded base displacement [m] and velocity [m/s] at times ``t`` [s] (of a network rig's wheel track ``track``;
    of its post ``post``: that post's ``[excitations.<post>]`` if the scenario gives one).

    Raises :class:`~.errors.ScenarioError` on ``excitation`` when the command is not finite or leaves the
    shaker's stroke (``rig.shaker.stroke``, either side of mid-stroke; ``stroke``: another one [m] and how to name it).
    """
    s = loaded.scenario
    with _generation_errors(loaded):
        excitation = s.excitations.get(post, s.excitation) if post is not None else s.excitation
        x, v = excitation.generate(t, s.seed, loaded.base_dir, track)
    scan = _Scan(loaded, stroke, f"excitations.{post}" if post in s.excitations else "excitation")
    scan.add(t, x, v)
    scan.verdict()
    return x, v


@contextmanager
def _generation_errors(loaded: LoadedScenario):
    """NumPy's floating-point warnings silenced; an excitation's refusal as a ScenarioError naming its key."""
    try:
        with np.errstate(all="ignore"):
            yield
    except RideFileError as err:
        raise loaded.error("excitation.path", str(err)) from None
    except ValueError as err:
        raise loaded.error("excitation", f"expected a valid excitation: {err}") from None


class _Scan:
    """What is wrong with a command seen piece by piece, said as for the whole: a non-finite displacement first, then
    the largest excursion beyond the stroke (its first sample), then a non-finite velocity."""

    def __init__(self, loaded: LoadedScenario, stroke: tuple[float, str] | None = None, key: str = "excitation") -> None:
        self.loaded, self.key = loaded, key
        self.stroke, self.stroke_name = stroke or (loaded.scenario.rig.shaker.stroke, "rig.shaker.stroke")
        self.peak, self.peak_x, self.peak_t = -1.0, 0.0, 0.0
        self.finite_v = True

    def add(self, t: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
        if not np.all(np.isfinite(x)):
            raise self.loaded.error(
                self.key, "expected a finite command; this one overflows (check the amplitudes, the scale, the ride file's values)"
            )
        if x.size:
            i = int(np.argmax(np.abs(x)))
            if abs(x[i]) > self.peak:
                self.peak, self.peak_x, self.peak_t = abs(x[i]), float(x[i]), float(t[i])
        self.finite_v = self.finite_v and bool(np.all(np.isfinite(v)))

    def verdict(self) -> None:
        stroke, x = self.stroke, self.peak_x
        if self.peak > stroke:
            raise self.loaded.error(
                self.key,
                f"expected a base motion within the shaker's stroke ({self.stroke_name} = +-{stroke * 1000:g} mm, {stroke / INCH:g} in), "
                f"the command reaches {x * 1000:.6g} mm ({x / INCH:.4g} in) at t = {self.peak_t:g} s",
            )
        if not self.finite_v:
            raise self.loaded.error(self.key, "expected a finite command; its velocity is not finite")


COMMAND_BLOCKS = 8
"""Blocks of :data:`twin.excitation.base.BLOCK` physics steps a run's command is generated in at a time (16384 steps, 8 s at 2 kHz)."""


class Command:
    """The commanded base motion of a run on its physics-step grid ``t = k dt``, ``k = 0 .. n_steps``, step by step.

    A command that is a function of time (every excitation but a ride file) is generated for the steps asked for
    only (:meth:`block`), so a long run holds a few seconds of it, never the whole; the values are those of the
    whole run's grid, bit for bit (blocks start at multiples of :data:`twin.excitation.base.BLOCK`). A ride file's
    (:attr:`~twin.excitation.base.Excitation.whole`) is generated once and kept.

    ``post``: the command of a network rig's post of that name, on wheel track ``track``: its ``[excitations.<post>]``
    if the scenario gives one, else the scenario's excitation, played the post's ``delay`` later (held at its value
    at t = 0, at rest, until then), within the post's own stroke (``posts.<post>.stroke``).
    """

    def __init__(self, loaded: LoadedScenario, n_steps: int, *, post: str | None = None, track: int = 0) -> None:
        s = loaded.scenario
        self.loaded, self.dt, self.size = loaded, s.dt, n_steps + 1
        excitation = s.excitation if post is None else s.excitations.get(post, s.excitation)
        self.delay, self.stroke, self.key = 0.0, None, "excitation"
        if post is not None:
            spec = loaded.rig_description.description.posts[post]
            self.delay, self.stroke = float(spec.delay), (float(spec.stroke), f"posts.{post}.stroke")
            self.key = f"excitations.{post}" if post in s.excitations else "excitation"
        self.post, self.whole = post, excitation.whole
        with _generation_errors(loaded):
            self._at = excitation.signal(s.seed, loaded.base_dir, track)
        self.kept: tuple[np.ndarray, np.ndarray] | None = self._generate(0, self.size) if excitation.whole else None

    def _times(self, k0: int, k1: int) -> np.ndarray:
        """The times the excitation is evaluated at for steps ``k0 .. k1 - 1`` [s]: a post's are its ``delay`` earlier, from 0."""
        t = np.arange(k0, k1) * self.dt
        return t if self.post is None else np.maximum(t - self.delay, 0.0)

    def _generate(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        if self.post is not None and self.whole and self.delay > 0:
            return self._delayed_whole(k0, k1)
        with _generation_errors(self.loaded):
            x, v = self._at(self._times(k0, k1))
        if self.post is not None:
            v = np.where(np.arange(k0, k1) * self.dt >= self.delay, v, 0.0)  # at rest until the delay
        return x, v

    def _delayed_whole(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """A delayed post's command of a :attr:`~twin.excitation.base.Excitation.whole` excitation (a ride file, whose
        velocity is ``np.gradient`` over the times given): evaluated at the delayed times from 0 on, each once (the
        clamped grid of :meth:`_times` repeats t = 0, and a gradient over repeated times is not finite), and held at
        its value at t = 0, at rest, until the delay."""
        t = np.arange(k0, k1) * self.dt
        moving = t >= self.delay
        tail = t[moving] - self.delay
        at_zero = bool(tail.size) and tail[0] == 0.0
        with _generation_errors(self.loaded):
            x_all, v_all = self._at(tail if at_zero else np.concatenate([[0.0], tail]))
        first = 0 if at_zero else 1
        x, v = np.full(t.shape, x_all[0]), np.zeros(t.shape)
        x[moving], v[moving] = x_all[first:], v_all[first:]
        return x, v

    def block(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """Commanded displacement [m] and velocity [m/s] at steps ``k0 .. k1 - 1`` (``k0`` a multiple of
        :data:`~twin.excitation.base.BLOCK` for bit-for-bit values; not checked: :meth:`check` the run first)."""
        if self.kept is not None:
            return self.kept[0][k0:k1], self.kept[1][k0:k1]
        return self._generate(k0, k1)

    def block_steps(self, ratio: int) -> int:
        """Steps per :meth:`block` for a run sampled every ``ratio`` steps: a block started at the multiple of
        :data:`~twin.excitation.base.BLOCK` at or below a control sample covers the next one; the whole run for a kept command."""
        if self.kept is not None:
            return self.size
        return BLOCK * (COMMAND_BLOCKS + -(-ratio // BLOCK))

    def check(self) -> None:
        """Refuse (ScenarioError on ``excitation``) a command that is not finite or leaves the shaker's stroke, as
        :func:`command_signal` on the whole grid would, holding one block at a time."""
        scan = _Scan(self.loaded, self.stroke, self.key)
        step = BLOCK * COMMAND_BLOCKS
        for k0 in range(0, self.size, step):
            k1 = min(self.size, k0 + step)
            scan.add(self._times(k0, k1), *self.block(k0, k1))
        scan.verdict()
