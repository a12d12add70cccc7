"""Reading a run's recordings back: MCAP channels as arrays, events, metadata; Rerun series.

:func:`read_mcap_channels` is the public entry point for analyses: it returns
the channels of a ``log.mcap`` under the same names as the run's time series
(``t_s``, ``ps_pa``, ``xr_m``, ...), in SI units, one array per channel.
It reads the protobuf ``/rig/<group>`` topics of any writer that declares
their schemas (FileDescriptorSet of double/float/integer fields), with a
vectorised fast path for fixed-layout messages such as twin's own.
"""

from __future__ import annotations

import json
import struct
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import NonSeekingReader, SeekingReader, make_reader
from mcap.summary import Summary

OP_MESSAGE, OP_CHUNK = 0x05, 0x06


# --------------------------------------------------------------------------- protobuf schema
def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7


def _fields(buf: bytes):
    """(field number, wire type, value) of a protobuf message (value: int or bytes)."""
    i = 0
    value: int | bytes
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 1:
            value, i = buf[i : i + 8], i + 8
        elif wire == 2:
            length, i = _varint(buf, i)
            value, i = buf[i : i + length], i + length
        elif wire == 5:
            value, i = buf[i : i + 4], i + 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        yield number, wire, value


def message_fields(descriptor_set: bytes, full_name: str) -> dict[int, tuple[str, int]]:
    """``{field number: (name, FieldDescriptorProto.type)}`` of message ``full_name`` in a FileDescriptorSet."""
    for number, _, file in _fields(descriptor_set):
        if number != 1:
            continue
        package, messages = "", []
        for fn, _, value in _fields(file):
            if fn == 2:
                package = value.decode()
            elif fn == 4:
                messages.append(value)
        for message in messages:
            name, fields = "", {}
            for fn, _, value in _fields(message):
                if fn == 1:
                    name = value.decode()
                elif fn == 2:
                    fname, fnum, ftype = "", 0, 0
                    for k, _, v in _fields(value):
                        if k == 1:
                            fname = v.decode()
                        elif k == 3:
                            fnum = v
                        elif k == 5:
                            ftype = v
                    fields[fnum] = (fname, ftype)
            if (f"{package}.{name}" if package else name) == full_name:
                return fields
    raise ValueError(f"message {full_name} not in its schema")


def _decode_one(payload: bytes, fields: dict[int, tuple[str, int]]) -> dict[str, float]:
    out = {}
    for number, wire, value in _fields(payload):
        if number not in fields:
            continue
        name, ftype = fields[number]
        if wire == 1:
            out[name] = struct.unpack("<d" if ftype == 1 else ("<q" if ftype in (16, 3) else "<Q"), value)[0]
        elif wire == 5:
            out[name] = struct.unpack("<f" if ftype == 2 else ("<i" if ftype == 15 else "<I"), value)[0]
        elif wire == 0:
            out[name] = float(value if ftype not in (3, 5, 18, 17) or value < 1 << 63 else value - (1 << 64))
    return out


def _decode_protobuf(payloads: list[bytes], fields: dict[int, tuple[str, int]]) -> dict[str, np.ndarray]:
    """Columns of a list of protobuf messages; numpy fast path when every message has the layout of the first."""
    names = [name for name, _ in fields.values()]
    if not payloads:
        return {name: np.zeros(0) for name in names}
    first = payloads[0]
    size = len(first)
    layout, i, ok = [], 0, True
    while i < size and ok:
        key, j = _varint(first, i)
        number, wire = key >> 3, key & 7
        if wire != 1 or number not in fields or fields[number][1] != 1:
            ok = False
            break
        layout.append((number, i, j))
        i = j + 8
    if ok and all(len(p) == size for p in payloads):
        raw = np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(len(payloads), size)
        tags_match = all(np.array_equal(raw[:, k0:k1], np.broadcast_to(raw[0, k0:k1], (len(payloads), k1 - k0))) for _, k0, k1 in layout)
        if tags_match:
            out = {name: np.full(len(payloads), 0.0) for name in names}  # proto3: absent = 0
            for number, _, k1 in layout:
                out[fields[number][0]] = raw[:, k1 : k1 + 8].copy().view("<f8").ravel()
            return out
    rows = [_decode_one(p, fields) for p in payloads]
    return {name: np.array([r.get(name, 0.0) for r in rows], dtype=float) for name in names}


# --------------------------------------------------------------------------- MCAP
def _messages_by_channel(path: Path) -> tuple[Summary, dict[int, list[int]], dict[int, list[bytes]]]:
    """All messages of a file, grouped by channel id: (summary, log times, payloads).

    Walks the chunks named by the chunk index (fast path for indexed files);
    falls back to mcap's streaming reader for files without a summary or chunk index
    (the summary's schemas and channels then completed from the records read), and for a file
    cut short (no footer: a run killed while it streamed its log) reads it up to its last complete chunk.
    """
    times: dict[int, list[int]] = defaultdict(list)
    payloads: dict[int, list[bytes]] = defaultdict(list)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        try:
            summary = reader.get_summary()
        except Exception:  # noqa: BLE001 - no footer: a file cut short (a run killed while it streamed its log)
            summary, reader = None, NonSeekingReader(fh)
            fh.seek(0)
        if summary is None or not summary.chunk_indexes:
            summary = summary or Summary()
            try:
                for schema, channel, message in reader.iter_messages(log_time_order=False):
                    if schema is not None:
                        summary.schemas.setdefault(schema.id, schema)
                    summary.channels.setdefault(channel.id, channel)
                    times[channel.id].append(message.log_time)
                    payloads[channel.id].append(message.data)
            except Exception:  # noqa: BLE001 - the cut: every complete chunk before it is read
                if isinstance(reader, SeekingReader):
                    raise
            return summary, times, payloads
        import lz4.frame
        import zstandard

        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            fh.seek(index.chunk_start_offset)
            head = fh.read(9)
            op, length = struct.unpack("<BQ", head)
            if op != OP_CHUNK:
                raise ValueError(f"{path}: chunk index points at opcode {op:#x}, not a chunk")
            body = fh.read(length)
            _, _, size, _ = struct.unpack_from("<QQQI", body, 0)
            k = 28
            (clen,) = struct.unpack_from("<I", body, k)
            compression = body[k + 4 : k + 4 + clen].decode()
            k += 4 + clen
            (rlen,) = struct.unpack_from("<Q", body, k)
            records = body[k + 8 : k + 8 + rlen]
            if compression == "zstd":
                records = zstandard.ZstdDecompressor().decompress(records, max_output_size=size)
            elif compression == "lz4":
                records = lz4.frame.decompress(records)
            elif compression:
                raise ValueError(f"{path}: unsupported chunk compression {compression!r}")
            i, end = 0, len(records)
            unpack = struct.unpack_from
            while i < end:
                op, length = unpack("<BQ", records, i)
                if op == OP_MESSAGE:
                    cid, _, log_time, _ = unpack("<HIQQ", records, i + 9)
                    times[cid].append(log_time)
                    payloads[cid].append(records[i + 9 + 22 : i + 9 + length])
                i += 9 + length
    return summary, times, payloads


def read_mcap_series(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every channel of a run's MCAP log with its own sample times: ``{name: (t_s, values)}`` (SI, same names as
    the run's time series). Each protobuf topic contributes its fields at the messages' ``log_time`` [s]: groups
    logged at different rates (``[record] rates``) are on topics of their own."""
    path = Path(path)
    summary, times, payloads = _messages_by_channel(path)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for cid, channel in sorted(summary.channels.items()):
        schema = summary.schemas.get(channel.schema_id)
        if channel.message_encoding != "protobuf" or schema is None or schema.encoding != "protobuf":
            continue
        t = np.array(times.get(cid, []), dtype=np.uint64).astype(float) / 1e9
        for name, values in _decode_protobuf(payloads.get(cid, []), message_fields(schema.data, schema.name)).items():
            out[name] = (t, values)
    return out


def read_mcap_channels(path: str | Path) -> dict[str, np.ndarray]:
    """The channels of a run's MCAP log as arrays, keyed like the run's time series.

    Every protobuf topic contributes its fields (channel names with SI units);
    ``t_s`` is the messages' ``log_time`` in seconds. All protobuf topics must
    share the same sample times (twin's logs do unless ``[record] rates`` gives
    groups rates of their own: :func:`read_mcap_series` reads those).

    Raises ``ValueError`` if topics disagree on their sample times.
    """
    return _one_time_base(read_mcap_series(path), path)


def _one_time_base(series: dict[str, tuple[np.ndarray, np.ndarray]], path) -> dict[str, np.ndarray]:
    """``{"t_s": times, name: values}`` of series sharing their times; ValueError naming the first that does not."""
    t_ref = None
    out: dict[str, np.ndarray] = {}
    for name, (t, values) in series.items():
        if t_ref is None:
            t_ref = t
        elif not np.array_equal(t, t_ref):
            raise ValueError(f"{path}: {name} has other sample times than the first channel (groups at other rates: read them as series)")
        out[name] = values
    return {"t_s": np.zeros(0) if t_ref is None else t_ref, **out}


def read_mcap_json(path: str | Path, topic: str) -> list[tuple[float, dict]]:
    """``(log time [s], decoded message)`` of every message on a JSON topic (e.g. ``/rig/events``)."""
    path = Path(path)
    summary, times, payloads = _messages_by_channel(path)
    out = []
    for cid, channel in summary.channels.items():
        if channel.topic == topic:
            out += [(t / 1e9, json.loads(p)) for t, p in zip(times[cid], payloads[cid])]
    return sorted(out, key=lambda m: m[0])


def read_mcap_metadata(path: str | Path, name: str = "twin") -> dict[str, str]:
    """The metadata record ``name`` of an MCAP file (twin writes scenario text, model, versions)."""
    with open(path, "rb") as fh:
        for record in make_reader(fh).iter_metadata():
            if record.name == name:
                return dict(record.metadata)
    raise KeyError(f"{path}: no metadata record named {name!r}")


# --------------------------------------------------------------------------- Rerun
def _arrow_to_numpy(column):
    """A numeric Arrow column (possibly list of list) as rows x instances; text as a Python list."""
    flat = column
    while str(flat.type).startswith(("list", "fixed_size_list", "large_list")):
        flat = flat.flatten()
    if not (str(flat.type).startswith(("double", "float", "int", "uint", "bool", "halffloat"))):
        return column.to_pylist()
    values = np.asarray(flat.to_numpy(zero_copy_only=False))
    return values.reshape(len(column), -1) if len(column) and values.size % len(column) == 0 else values


def read_rrd_entities(path: str | Path) -> dict[str, dict[str, Any]]:
    """Components of a recording: ``{entity: {"sim_time": s, component: values, "static": {...}}}``.

    Temporal values are numpy arrays (rows x instances); several chunks of one
    entity are concatenated in time order. Static components are under
    ``"static"`` as Python lists of their single row.
    """
    from rerun.chunk import RrdReader

    parts: dict[str, list[dict[str, Any]]] = defaultdict(list)
    static: dict[str, dict[str, Any]] = defaultdict(dict)
    for chunk in RrdReader(str(path)).store().stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n != "rerun.controls.RowId"]
        if chunk.is_static:
            for name in names:
                static[chunk.entity_path][name] = batch.column(name).to_pylist()[-1]
            continue
        if "sim_time" not in chunk.timeline_names:
            continue
        cols: dict[str, Any] = {"sim_time": batch.column("sim_time").cast("int64").to_numpy() / 1e9}
        for name in names:
            if name in chunk.timeline_names:
                continue
            cols[name] = _arrow_to_numpy(batch.column(name))
        parts[chunk.entity_path].append(cols)
    out: dict[str, dict[str, Any]] = {}
    for entity, chunks in parts.items():
        chunks.sort(key=lambda c: c["sim_time"][0] if len(c["sim_time"]) else 0.0)
        merged: dict[str, Any] = {}
        for k in set().union(*chunks):
            pieces = [c[k] for c in chunks if k in c]
            merged[k] = np.concatenate(pieces) if all(isinstance(p, np.ndarray) for p in pieces) else sum((list(p) for p in pieces), [])
        out[entity] = merged
    for entity, comps in static.items():
        out.setdefault(entity, {})["static"] = comps
    return out


def read_rrd_series(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every plotted channel of a twin recording with its own sample times: ``{name: (t_s, values)}``, in SI.

    Each plot entity carries its channel names and display scales (static ``twin_channels`` / ``twin_scales``; a
    network rig's also ``twin_offsets``, subtracted before scaling: its gauge pressures), so any group selection reads back. Values are float64 (Rerun ``Scalars``), so they match the run exactly up to the
    display scaling. The rows are as logged: each group at its rate and, in a long run's envelope spans (the
    ``run/recording`` entity's ``twin_budget``), a min and a max row per bin (:func:`twin.files.record.budget.envelope`).
    """
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for comps in read_rrd_entities(path).values():
        meta = comps.get("static", {})
        if "twin_channels" not in meta or "Scalars:scalars" not in comps:
            continue
        values = comps["Scalars:scalars"]
        offsets = meta.get("twin_offsets") or [0.0] * len(meta["twin_channels"])
        for k, (name, scale, offset) in enumerate(zip(meta["twin_channels"], meta["twin_scales"], offsets)):
            out[name] = (comps["sim_time"], values[:, k] / scale + offset)
    return out


def read_rrd_channels(path: str | Path) -> dict[str, np.ndarray]:
    """The plotted channels of a twin recording, back in SI units, keyed by channel name, plus ``t_s``
    (:func:`read_rrd_series` with one time base: ValueError when the channels were logged at different times)."""
    return _one_time_base(read_rrd_series(path), path)


def read_rrd_budget(path: str | Path) -> dict[str, Any]:
    """What a twin recording states it holds (its ``run/recording`` entity): ``controller_rate_hz``, ``rates_hz``
    (group -> Hz), ``envelope_rate_hz`` (None without an envelope) and ``envelope_spans_s`` ([start, end] pairs)."""
    from .rerun_log import STATEMENT_ENTITY

    static = read_rrd_entities(path).get(f"/{STATEMENT_ENTITY}", {}).get("static", {})
    if "twin_budget" not in static:
        raise KeyError(f"{path}: no {STATEMENT_ENTITY} entity")
    value = static["twin_budget"]
    return json.loads(value[0] if isinstance(value, list) else value)
