"""Measured rig records: readers (one module per format), the channel map, and the synthetic-record generator.

Not to be confused with :mod:`twin.files.record`, which writes a run's recordings (Rerun, MCAP). Here, data a rig
recorded comes in: :func:`read_record` reads a file into a :class:`Record` (channels on their own time bases,
the units the file declares, its metadata and SHA-256); a :class:`~twin.measured.channel_map.ChannelMap` (TOML)
says which channel is which twin quantity and in what unit, and :func:`~twin.measured.channel_map.ChannelMap.apply`
turns a record into :class:`~twin.measured.channel_map.Measured` arrays in SI on one time grid (the control rate).

    >>> from twin.measured import read_record, load_map
    >>> record = read_record("examples/records/synthetic_sweep.mf4")
    >>> measured = load_map("examples/records/synthetic.map.toml").apply(record, rate=1000.0)
    >>> measured.t_s, measured.channels["xs_m"]

Formats by suffix: ``.csv`` ``.txt`` (CSV), ``.parquet`` ``.pq``, ``.mf4`` ``.mdf`` (MDF4, needs asammdf),
``.tdms`` (needs npTDMS), ``.rsp`` ``.drv`` ``.tim`` ``.rpc`` (RPC-III). Bad input raises :class:`RecordError`
(a :class:`~twin.scenario.ScenarioError`: one line naming the file and the channel or key).

An app (docs/architecture.md): it may import the run API, the batch runner, everything below them and the other
apps.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path

from .base import MIN_SAMPLES, Record, RecordChannel, RecordError, record_error
from .formats import BY_SUFFIX, FORMATS


def read_record(path: str | Path, time: str | None = None) -> Record:
    """Read the record at ``path`` with the reader its suffix names (:data:`twin.measured.formats.FORMATS`).

    ``time``: the time column of a CSV or Parquet table (or TDMS group), when it is not detected by its name.
    Raises :class:`RecordError` for a missing, unreadable, truncated or corrupt file, or an unknown suffix.
    """
    path = Path(path)
    form = BY_SUFFIX.get(path.suffix.lower())
    if form is None:
        raise record_error(path, "", f"expected a record file ending in one of {', '.join(BY_SUFFIX)}, got {path.suffix or 'no suffix'!r}")
    if not path.is_file():
        raise record_error(path, "", "no such record file" if not path.exists() else "expected a record file, got a folder")
    try:
        return import_module(f".{form.module}", __name__).read(path, time)
    except OSError as err:
        raise record_error(path, "", f"cannot read it: {err.strerror or err}") from None
    except MemoryError:
        raise record_error(path, "", "cannot read it: it does not fit in memory") from None


def load_map(path: str | Path, quantities: dict[str, tuple[str, str, str]] | None = None):
    """The :class:`~twin.measured.channel_map.ChannelMap` in the TOML file ``path`` (RecordError naming the key on bad
    input), naming ``quantities`` (default: the single-spring rig's; a network rig's: :func:`twin.measured.rig_quantities.quantities_of`)."""
    from .channel_map import load

    return load(path, quantities)


__all__ = ["FORMATS", "MIN_SAMPLES", "Record", "RecordChannel", "RecordError", "read_record", "load_map"]
