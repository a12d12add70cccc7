"""What a record holds (``twin records show``) and a starter channel map for it (``twin records map``).

:func:`inventory` lists every channel of a record in any supported format: its unit as the file declares it, its
sample count and rate (the median interval; "irregular" when the intervals spread more than 1 %), its time span,
its range and mean, and the non-finite samples it has; then what the file says about itself (header comments,
properties). :func:`starter_map` guesses which twin quantity each channel is from the words of its name and its
unit (:data:`GUESSES`; a pressure unit makes it ``ps``, or ``pr`` with an accumulator's word) and writes a map with the guesses filled in and every other channel listed as a comment, for the user to
check: a guess is a guess, and a channel in volts needs its transducer's sensitivity. A network rig's quantities are
named after its elements (``xs_front_left``): the starter map uses the single-spring rig's names.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .base import Record

GUESSES = (
    ("valve_voltage", {"valve", "cmd", "command", "drive", "voltage"}),
    ("as", {"as", "acc", "accel", "acceleration", "accelerometer"}),
    ("pr", {"pr", "accumulator", "accu", "tank", "reservoir"}),
    ("ps", {"ps", "spring", "bag", "bellows"}),
    ("xr", {"xr", "stroke", "relative"}),
    ("xd", {"xd", "base", "table", "shaker", "post", "platen", "road"}),
    ("xs", {"xs", "carrier", "body", "mass", "sprung"}),
)
"""Twin quantity and the words of a channel's name that suggest it (the name split at every non-letter, non-digit),
in the order tried: the first that matches wins (``As_carrier`` is an acceleration, not the carrier's position)."""
PRESSURE_UNITS = re.compile(r"^(k|M)?Pa|psi|bar", re.I)


def _rate(time: np.ndarray) -> tuple[float, bool]:
    """(median sample rate [Hz], whether the intervals spread more than 1 % around it)."""
    if time.size < 2:
        return math.nan, False
    dt = np.diff(time)
    median = float(np.median(dt))
    if not median > 0:
        return math.nan, True
    return 1.0 / median, bool(np.any(np.abs(dt - median) > 0.01 * median))


def inventory(record: Record) -> list[str]:
    """The lines ``twin records show`` prints of ``record`` (module docstring)."""
    lines = [f"{record.path}: {record.format}, {len(record.channels)} channel(s), sha256 {record.sha256[:16]}"]
    width = max([7, *(len(name) for name in record.channels)])
    lines.append(f"  {'channel':<{width}}  {'unit':<8} {'samples':>8} {'rate':>12} {'from':>9} {'to':>9} {'min':>11} {'max':>11} {'mean':>11}")
    for name, ch in record.channels.items():
        rate, irregular = _rate(ch.time)
        finite = np.isfinite(ch.values)
        values = ch.values[finite]
        stats = (f"{values.min():11.4g} {values.max():11.4g} {values.mean():11.4g}") if values.size else f"{'-':>11} {'-':>11} {'-':>11}"
        rate_text = "-" if not math.isfinite(rate) else (f"~{rate:.4g} Hz" if irregular else f"{rate:.4g} Hz")
        span = f"{ch.time[0]:9.4g} {ch.time[-1]:9.4g}" if ch.time.size else f"{'-':>9} {'-':>9}"
        bad = f"  {int((~finite).sum())} not finite" if not finite.all() else ""
        constant = "  (constant)" if values.size > 1 and float(np.ptp(values)) == 0.0 else ""
        lines.append(f"  {name:<{width}}  {ch.unit or '-':<8} {ch.time.size:>8} {rate_text:>12} {span} {stats}{bad}{constant}")
    if record.metadata:
        lines.append("  what the file says:")
        lines += [f"    {key}: {' '.join(str(value).split())[:150]}" for key, value in record.metadata.items()]
    return lines


def guess(name: str, unit: str) -> str | None:
    """The twin quantity channel ``name`` (in ``unit``) most likely is, or None."""
    words = set(re.split(r"[^a-z0-9]+", name.lower().replace("_", " ")))
    if PRESSURE_UNITS.search(unit or ""):
        return "pr" if words & dict(GUESSES)["pr"] else "ps"
    for quantity, keys in GUESSES:
        if words & keys:
            return quantity
    return None


def starter_map(record: Record) -> str:
    """A channel map for ``record`` with a guess per channel (module docstring), as TOML text to check and edit."""
    lines = [
        f"# A starter channel map for {record.path.name}, written by `twin records map`: the quantities are guesses from the",
        "# channels' names and units. Check every one; give a channel in volts its transducer's sensitivity",
        '# (sensitivity = "0.2 V/in"), a pressure whether it is gauge or absolute; the other channels are listed at the end.',
        "",
    ]
    taken: set[str] = set()
    rest = []
    for name, ch in record.channels.items():
        quantity = guess(name, ch.unit)
        if quantity is None or quantity in taken:
            rest.append((name, ch.unit))
            continue
        taken.add(quantity)
        lines.append(f"[channels.{quantity}]")
        lines.append(f'channel = "{name}"')
        if (ch.unit or "").strip().upper() == "V" and quantity != "valve_voltage":
            example = "0.016 V/psi" if quantity in ("ps", "pr") else "0.2 V/in"
            lines.append(f'# the record holds volts: give the transducer\'s sensitivity, e.g. sensitivity = "{example}"')
        elif not ch.unit:
            lines.append('# the file declares no unit: unit = "..." (or a sensitivity)')
        if quantity in ("ps", "pr"):
            lines.append('pressure = "gauge"  # or "absolute": check')
        lines.append("")
    if rest:
        lines.append("# not guessed (or a second candidate for a quantity already taken):")
        lines += [f"#   {name} [{unit or 'no unit'}]" for name, unit in rest]
    return "\n".join(lines).rstrip() + "\n"
