"""The results table: one row per variant, written as Parquet (``results.parquet``) and CSV (``results.csv``).

Columns, in order:

* ``variant`` (1-based), ``id`` (first 12 hex digits of the cache key);
* one column per swept key (e.g. ``rig.accumulator.volume``) holding the
  variant's *resolved* value in SI units (``controller`` holds a label when
  the sweep lists controllers), and ``label``, the swept values as written;
* ``status`` (``ok``, ``interlock``, ``diverged``, ``error``, ``invalid``,
  ``crashed``, ``pending``), ``error`` (one line, empty if none), ``passed``
  (every expectation of the scenario held; empty unless ``ok``), ``pareto``
  (on the isolation-versus-stroke Pareto front among the variants that completed
  clear of the bump stops; false for one that hit them, empty unless ``ok``);
* every metric of ``metrics.json`` (:data:`twin.scenario.metric_names.METRIC_NAMES`; the
  name carries the unit), over the samples up to a stop for interlocked runs;
* ``stop_time_s`` (time of the stopping event), ``elapsed_s`` (the variant's
  wall time in its worker: build, run, metrics), ``cached`` (reused from an
  earlier run), ``attempts``, ``worker`` (host:pid), ``twin_version``, ``key``
  (the full cache key), ``command`` (a ``twin run`` line that reproduces it)
  and ``run_folder`` (the variant's run folder, relative to the sweep folder,
  when recording was on).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..scenario.metric_names import METRIC_NAMES
from ..util.atomic import atomic_file

INT_METRICS = ("bumpstop_hits",)
HEAD = ("variant", "id")
MIDDLE = ("label", "status", "error", "passed", "pareto")
TAIL = ("stop_time_s", "elapsed_s", "cached", "attempts", "worker", "twin_version", "key", "command", "run_folder")


def _param_type(pa, values: list[Any]):
    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def given_column(key: str, unit: str) -> str:
    """The column of swept ``key`` in the unit the sweep file wrote it in: ``rig.accumulator.volume [gal]``."""
    return f"{key} [{unit}]"


def schema(dims: list[str], rows: list[dict], metrics: Sequence[str] = METRIC_NAMES, display: dict[str, tuple[str, float]] | None = None):
    import pyarrow as pa

    fields = [pa.field("variant", pa.int64()), pa.field("id", pa.string())]
    for d in dims:
        fields.append(pa.field(d, _param_type(pa, [r.get(d) for r in rows])))
        if display and d in display:  # beside the SI column, the same values in the unit the sweep file used
            fields.append(pa.field(given_column(d, display[d][0]), pa.float64(), metadata={"unit": display[d][0], "per_si": repr(display[d][1])}))
    fields += [
        pa.field("label", pa.string()),
        pa.field("status", pa.string()),
        pa.field("error", pa.string()),
        pa.field("passed", pa.bool_()),
        pa.field("pareto", pa.bool_()),
    ]
    fields += [pa.field(m, pa.int64() if m in INT_METRICS or m.startswith("bumpstop_hits") else pa.float64()) for m in metrics]
    fields += [
        pa.field("stop_time_s", pa.float64()),
        pa.field("elapsed_s", pa.float64()),
        pa.field("cached", pa.bool_()),
        pa.field("attempts", pa.int64()),
        pa.field("worker", pa.string()),
        pa.field("twin_version", pa.string()),
        pa.field("key", pa.string()),
        pa.field("command", pa.string()),
        pa.field("run_folder", pa.string()),
    ]
    return pa.schema(fields)


def _cell(field, value):
    import pyarrow as pa

    if value is None:
        return None
    if pa.types.is_string(field.type) and not isinstance(value, str):
        return json.dumps(value) if isinstance(value, (dict, list)) else str(value)
    if pa.types.is_floating(field.type):
        return float(value)
    if pa.types.is_integer(field.type):
        try:
            return int(value)
        except (TypeError, ValueError, OverflowError):
            return None
    return value


def write(
    folder: Path,
    dims: list[str],
    rows: list[dict],
    metadata: dict[str, Any],
    metrics: Sequence[str] = METRIC_NAMES,
    display: dict[str, tuple[str, float]] | None = None,
) -> list[Path]:
    """Write ``results.parquet`` and ``results.csv`` into ``folder`` (a column per metric of ``metrics``; per swept key
    of ``display``, ``{key: (unit, per_si)}``, a column in the unit the sweep file used beside the SI one); return their paths."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    sch = schema(dims, rows, metrics, display)
    given = {given_column(k, unit): (k, per_si) for k, (unit, per_si) in (display or {}).items()}

    def value(field, row):
        if field.name in given:
            key, per_si = given[field.name]
            si = row.get(key)
            return float(si) * per_si if isinstance(si, (int, float)) and not isinstance(si, bool) else None
        return _cell(field, row.get(field.name))

    data = {f.name: [value(f, r) for r in rows] for f in sch}
    table = pa.table(data, schema=sch).replace_schema_metadata({"twin.sweep": json.dumps(metadata, default=str)})
    paths = []
    for name, write_fn in (("results.parquet", lambda fh: pq.write_table(table, fh)), ("results.csv", lambda fh: pcsv.write_csv(table, fh))):
        path = folder / name
        with atomic_file(path) as fh:
            write_fn(fh)
        paths.append(path)
    return paths


def read(path: str | Path):
    """A sweep's results table (``results.parquet``, or a sweep folder holding one) as a ``pyarrow.Table``.

    ``.to_pandas()`` gives a DataFrame (needs pandas), ``.to_pylist()`` one dict per variant,
    ``.column("rms_xs_m")`` one column; ``.schema.metadata[b"twin.sweep"]`` holds the sweep's description (JSON).
    A table written before the run statuses were one vocabulary reads with its ``ok`` rows as ``completed``.
    """
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / "results.parquet"
    table = pq.read_table(path)
    if "status" in table.schema.names:  # results written before the statuses were one vocabulary: "ok" is "completed" (until 0.2)
        where = table.schema.get_field_index("status")
        status = table.column(where)
        renamed = pc.if_else(pc.equal(status, "ok"), pa.scalar("completed"), status)
        table = table.set_column(where, table.schema.field(where), renamed)
    return table
