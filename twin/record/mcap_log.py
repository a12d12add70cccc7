"""MCAP log of a finished run: every channel, Foxglove transforms, events, metadata.

Topics
------
``/rig/motion``      protobuf ``twin.rig.Motion``: Xd command, Xd, Xs, Xr, dXr/dt, spring and shaker forces
``/rig/pneumatics``  protobuf ``twin.rig.Pneumatics``: Ps, Pr, gas temperatures and masses, mass flow, valve voltage and opening
``/rig/sensors``     protobuf ``twin.rig.Sensors``: the three transducer voltages
``/rig/controller``  protobuf ``twin.rig.Controller``: every ``ctrl_*`` channel (when the controller has any)
``/rig/other``       protobuf ``twin.rig.Other``: channels twin.record does not know yet
``/rig/tf``          ``foxglove.FrameTransform`` (jsonschema + json), ``world`` -> ``table`` and ``world`` -> ``carrier`` per sample
``/rig/scene``       ``foxglove.SceneUpdate`` (jsonschema + json) at t = 0: the rig's geoms on the frames ``world``, ``table``, ``carrier``
``/rig/events``      ``twin.Event`` (jsonschema + json): bump-stop hits, interlocks, Ctrl-C

Protobuf topics carry one message per sample with one ``double`` per channel,
named as the channel with its SI unit (``ps_pa``, ``xr_m``, ...); the units
are also in the channel metadata (``units``, JSON). Which groups fill which
topic: :data:`twin.record.streams.MCAP_TOPICS`.

``log_time`` = ``publish_time`` = simulation time in ns. A metadata record
``twin`` carries the scenario text (and its resolved form), the pneumatic
model, the controller, the package and MuJoCo versions, the run status.

Why protobuf for the bulk topics (``benchmarks/record_cost.py`` measures it
on the 60 s default run): JSON costs one Python string format per message
(about 10 us a message with mcap-python's Writer, 1.9 s for the bulk topics),
protobuf one ``struct.pack`` (5 us, 0.9 s); but a protobuf message of doubles
has a fixed layout, so numpy encodes every sample at once (0.4 us a message,
0.07 s), 20 % smaller than JSON, exact, and NaN-safe.

The writer is a small vectorised MCAP writer: every message record of a
sample row has a fixed size, so the rows of all per-sample streams form one
numpy structured array; chunks (zstd) are slices of it with the sparse
messages (scene, events) inserted at their time, each followed by its
message index records; the summary section repeats schemas and channels and
holds statistics, metadata and chunk indexes, and summary offsets; data
section, chunk and summary CRCs are written. Checked by ``rerun mcap check``
and mcap-python's reader with CRC validation.
"""

from __future__ import annotations

import json
import os
import struct
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import zstandard

from .. import __version__
from .config import RecordConfig
from .geometry import RigGeometry, load_geometry
from .streams import topic_fields, unit_of

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x07, 0x08, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F
MESSAGE_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time
CHUNK_BYTES = 2 * 1024 * 1024  # uncompressed chunk size target
CHUNKS_PER_BLOCK = 8  # sample rows are encoded this many chunks at a time (bounded memory for long runs)
ZSTD_LEVEL = 1  # measured on twin logs: faster than 3 and no larger
PROFILE = ""
LIBRARY = f"twin/{__version__} (twin.record.mcap_log)"


# --------------------------------------------------------------------------- encoding helpers
def _s(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _map(items: dict[str, str]) -> bytes:
    body = b"".join(_s(k) + _s(v) for k, v in items.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _pb_len(field: int, payload: bytes) -> bytes:
    return _varint(field << 3 | 2) + _varint(len(payload)) + payload


def _pb_varint(field: int, value: int) -> bytes:
    return _varint(field << 3) + _varint(value)


def proto_schema(package: str, message: str, fields: list[str]) -> bytes:
    """A serialized ``google.protobuf.FileDescriptorSet`` declaring ``message`` with one double per field.

    Field numbers are 1, 2, ... in order (label optional, type double, proto3).
    """
    type_double, label_optional = 1, 1
    body = _pb_len(1, message.encode())
    for number, name in enumerate(fields, start=1):
        field = _pb_len(1, name.encode()) + _pb_varint(3, number) + _pb_varint(4, label_optional) + _pb_varint(5, type_double) + _pb_len(10, name.encode())
        body += _pb_len(2, field)
    file = _pb_len(1, f"{package.replace('.', '/')}/{message.lower()}.proto".encode()) + _pb_len(2, package.encode()) + _pb_len(4, body) + _pb_len(12, b"proto3")
    return _pb_len(1, file)


# --------------------------------------------------------------------------- JSON schemas
_NUM = {"type": "number"}
_TIME = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_VEC3 = {"type": "object", "title": "foxglove.Vector3", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}, "required": ["x", "y", "z"]}
_QUAT = {"type": "object", "title": "foxglove.Quaternion", "properties": {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM}, "required": ["x", "y", "z", "w"]}
_COLOR = {"type": "object", "title": "foxglove.Color", "properties": {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM}, "required": ["r", "g", "b", "a"]}
_POSE = {"type": "object", "title": "foxglove.Pose", "properties": {"position": _VEC3, "orientation": _QUAT}, "required": ["position", "orientation"]}

FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": _QUAT,
    },
    "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
}

_CUBE = {"type": "object", "title": "foxglove.CubePrimitive", "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR}, "required": ["pose", "size", "color"]}
_CYLINDER = {
    "type": "object",
    "title": "foxglove.CylinderPrimitive",
    "properties": {"pose": _POSE, "size": _VEC3, "bottom_scale": _NUM, "top_scale": _NUM, "color": _COLOR},
    "required": ["pose", "size", "bottom_scale", "top_scale", "color"],
}
_ANY_ARRAY = {"type": "array", "items": {"type": "object"}}
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": _ANY_ARRAY,
        "entities": {
            "type": "array",
            "items": {
                "title": "foxglove.SceneEntity",
                "type": "object",
                "properties": {
                    "timestamp": _TIME,
                    "frame_id": {"type": "string"},
                    "id": {"type": "string"},
                    "lifetime": {"type": "object", "title": "duration", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
                    "frame_locked": {"type": "boolean"},
                    "metadata": _ANY_ARRAY,
                    "arrows": _ANY_ARRAY,
                    "cubes": {"type": "array", "items": _CUBE},
                    "spheres": _ANY_ARRAY,
                    "cylinders": {"type": "array", "items": _CYLINDER},
                    "lines": _ANY_ARRAY,
                    "triangles": _ANY_ARRAY,
                    "texts": _ANY_ARRAY,
                    "models": _ANY_ARRAY,
                },
            },
        },
    },
    "required": ["deletions", "entities"],
}

EVENT_SCHEMA = {
    "title": "twin.Event",
    "description": "Something that happened during a run (bump-stop hit, interlock, Ctrl-C)",
    "type": "object",
    "properties": {
        "time_s": {"type": "number", "description": "[s] simulation time"},
        "name": {"type": "string"},
        "detail": {"type": "string"},
        "terminal": {"type": "boolean", "description": "the event ended the run"},
    },
    "required": ["time_s", "name", "detail", "terminal"],
}


# --------------------------------------------------------------------------- fixed-width payloads
SPACE, ZERO = 32, 48


def _int_digits(values: np.ndarray, width: int) -> np.ndarray:
    """Non-negative integers as right-aligned ASCII digits, space padded: uint8 (n, width)."""
    original = values.astype(np.int64)
    if len(original) and (original.min() < 0 or original.max() >= 10**width):
        raise ValueError("integer outside its field")
    v = original.astype(np.int32 if width <= 9 else np.int64)
    digits = np.empty((width, len(v)), dtype=v.dtype)
    for k in range(width - 1, -1, -1):
        np.divmod(v, 10, out=(v, digits[k]))
    out = (digits + ZERO).astype(np.uint8).T
    if width > 1:  # leading zeros -> spaces (keep the last digit)
        powers = 10 ** np.arange(width - 1, 0, -1, dtype=np.int64)
        out = np.where(original[:, None] < powers[None, :], SPACE, out[:, :-1]).astype(np.uint8)
        out = np.concatenate([out, (digits[-1] + ZERO).astype(np.uint8)[:, None]], axis=1)
    return out


def _fixed_point_width(values: np.ndarray) -> int:
    """Integer-part width (with a place for the sign) for :func:`_fixed_point` of ``values``."""
    return len(str(int(np.abs(np.nan_to_num(values)).max(initial=0.0)) + 1)) + 1


def _fixed_point(values: np.ndarray, decimals: int, int_width: int) -> np.ndarray:
    """Finite floats as right-aligned JSON numbers with ``decimals`` decimals, space padded: uint8 (n, w)."""
    scaled = np.round(np.nan_to_num(values) * 10.0**decimals).astype(np.int64)
    negative = scaled < 0
    whole, frac = np.divmod(np.abs(scaled), 10**decimals)
    head = _int_digits(whole, int_width)
    if negative.any():
        rows = np.flatnonzero(negative)
        first = np.argmax(head[rows] != SPACE, axis=1)  # first digit (int_width > digits: never 0)
        head[rows, first - 1] = ord("-")
    tail = _int_digits(frac, decimals)
    tail[tail == SPACE] = ZERO  # the fraction keeps its leading zeros
    dot = np.full((len(values), 1), ord("."), dtype=np.uint8)
    return np.concatenate([head, dot, tail], axis=1)


def _text(piece: str, n: int) -> np.ndarray:
    raw = np.frombuffer(piece.encode(), dtype=np.uint8)
    return np.broadcast_to(raw, (n, len(raw)))


class FrameTransformsJson:
    """``foxglove.FrameTransform`` JSON, world -> ``child``, for sample rows ``lo:hi`` (a column of a stream).

    Fixed width for the whole file (numbers right-aligned after spaces: valid
    JSON), built with numpy for a block of samples at once; translation in m
    with 9 decimals.
    """

    def __init__(self, child: str, xy: np.ndarray, z: np.ndarray, ns: np.ndarray) -> None:
        self.z, self.ns = z, ns.astype(np.int64)
        self.sec_width = len(str(int(self.ns.max(initial=0)) // 1_000_000_000))
        self.z_width = _fixed_point_width(z)
        self.head = '{"timestamp":{"sec":'
        self.middle = f'}},"parent_frame_id":"world","child_frame_id":"{child}","translation":{{"x":{float(xy[0])!r},"y":{float(xy[1])!r},"z":'
        self.tail = '},"rotation":{"x":0,"y":0,"z":0,"w":1}}'
        self.width = len(self.head) + self.sec_width + len(',"nsec":') + 9 + len(self.middle) + self.z_width + 1 + 9 + len(self.tail)

    def __call__(self, lo: int, hi: int) -> np.ndarray:
        n = hi - lo
        sec, nsec = np.divmod(self.ns[lo:hi], 1_000_000_000)
        return np.concatenate([
            _text(self.head, n), _int_digits(sec, self.sec_width), _text(',"nsec":', n), _int_digits(nsec, 9),
            _text(self.middle, n), _fixed_point(self.z[lo:hi], 9, self.z_width), _text(self.tail, n),
        ], axis=1)


def _scene_update(geometry: RigGeometry) -> dict:
    def pose(g):
        q = g.quat_xyzw
        pos = g.pos + (geometry.bodies.get(g.body, np.zeros(3)) if g.body not in ("table", "carrier") else 0.0)
        return {"position": dict(zip("xyz", map(float, pos))), "orientation": dict(zip("xyzw", map(float, q)))}

    colour = lambda g: dict(zip("rgba", map(float, g.rgba)))  # noqa: E731
    entities = {}
    for g in geometry.geoms:
        frame = g.body if g.body in ("table", "carrier") else "world"
        e = entities.setdefault(g.body, {
            "timestamp": {"sec": 0, "nsec": 0}, "frame_id": frame, "id": f"rig/{g.body}", "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True, "metadata": [], "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
            "triangles": [], "texts": [], "models": [],
        })
        if g.kind == "box":
            e["cubes"].append({"pose": pose(g), "size": dict(zip("xyz", map(float, 2 * g.size))), "color": colour(g)})
        elif g.kind in ("cylinder", "capsule"):  # capsules (the pipe) drawn as cylinders of the same length
            length = 2 * g.size[1] + (2 * g.size[0] if g.kind == "capsule" else 0.0)
            d = 2 * float(g.size[0])
            e["cylinders"].append({"pose": pose(g), "size": {"x": d, "y": d, "z": float(length)}, "bottom_scale": 1.0, "top_scale": 1.0, "color": colour(g)})
        elif g.kind == "sphere":
            d = 2 * float(g.size[0])
            e["spheres"].append({"pose": pose(g), "size": {"x": d, "y": d, "z": d}, "color": colour(g)})
    return {"deletions": [], "entities": list(entities.values())}


# --------------------------------------------------------------------------- the file
class _File:
    """Byte sink that tracks the offset and the data-section CRC."""

    def __init__(self, fh) -> None:
        self.fh = fh
        self.offset = 0
        self.crc = 0

    def write(self, data) -> int:
        start = self.offset
        self.fh.write(data)
        self.crc = zlib.crc32(data, self.crc)
        self.offset += len(data)
        return start


@dataclass
class _Stream:
    """One message per sample row on ``channel_id``; payload bytes of the same size in every row."""

    channel_id: int
    payload_fields: list  # numpy dtype fields, names relative to the stream
    constants: dict  # field -> value, the same in every row (protobuf tags)
    columns: dict  # field -> (n,) array, or callable (lo, hi) -> the rows lo:hi


def _protobuf_stream(channel_id: int, values: list[np.ndarray]) -> _Stream:
    """Fields numbered 1.. in order, wire type 1 (64-bit): tag bytes then a little-endian double each."""
    fields, constants, columns = [], {}, {}
    for number, column in enumerate(values, start=1):
        tag = np.frombuffer(_varint(number << 3 | 1), dtype=np.uint8)
        fields.append((f"k{number}", np.uint8, (len(tag),)))
        fields.append((f"v{number}", "<f8"))
        constants[f"k{number}"] = tag
        columns[f"v{number}"] = column
    return _Stream(channel_id, fields, constants, columns)


def _bytes_stream(channel_id: int, width: int, payload) -> _Stream:
    """Fixed-width raw payloads: ``payload(lo, hi)`` -> uint8 (hi - lo, width)."""
    return _Stream(channel_id, [("p", np.uint8, (width,))], {}, {"p": payload})


def _row_dtype(streams: list[_Stream]) -> tuple[np.dtype, np.ndarray, list[int]]:
    """Layout of a sample row (the message records of every stream), its constant template, stream offsets."""
    fields = []
    for j, st in enumerate(streams):
        fields += [(f"{j}op", np.uint8), (f"{j}len", "<u8"), (f"{j}ch", "<u2"), (f"{j}seq", "<u4"), (f"{j}lt", "<u8"), (f"{j}pt", "<u8")]
        fields += [(f"{j}{f[0]}", *f[1:]) for f in st.payload_fields]
    dtype = np.dtype(fields)
    template = np.zeros(1, dtype=dtype)
    offsets = []
    for j, st in enumerate(streams):
        payload = sum(np.dtype((f[1], f[2]) if len(f) > 2 else f[1]).itemsize for f in st.payload_fields)
        offsets.append(dtype.fields[f"{j}op"][1])
        template[f"{j}op"], template[f"{j}len"], template[f"{j}ch"] = OP_MESSAGE, MESSAGE_HEADER + payload, st.channel_id
        for name, value in st.constants.items():
            template[f"{j}{name}"] = value
    return dtype, template, offsets


def _sample_rows(streams: list[_Stream], template: np.ndarray, ns: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Sample rows ``lo:hi`` as one structured array: the constants in one copy, then the columns."""
    rows = np.repeat(template, hi - lo)
    seq = np.arange(lo, hi, dtype=np.uint32)
    for j, st in enumerate(streams):
        rows[f"{j}seq"], rows[f"{j}lt"], rows[f"{j}pt"] = seq, ns[lo:hi], ns[lo:hi]
        for name, column in st.columns.items():
            rows[f"{j}{name}"] = column(lo, hi) if callable(column) else column[lo:hi]
    return rows


def _compress(data) -> tuple[int, bytes]:
    """CRC-32 of a chunk's records and their zstd compression (both release the GIL: run in threads)."""
    return zlib.crc32(data), zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress(data)


def write_mcap(path: Path, loaded, result, config: RecordConfig, channels: dict[str, np.ndarray]) -> Path:
    """Write ``path`` (an .mcap) from a finished run; ``channels`` at the logging rate.

    Written under a temporary name and renamed into place once complete.
    """
    groups = config.mcap_groups
    n = len(channels["t_s"])
    ns = np.round(channels["t_s"] * 1e9).astype(np.uint64)

    schemas: list[bytes] = []
    chans: list[bytes] = []
    streams: list[_Stream] = []
    sparse: list[tuple[int, int, bytes]] = []  # log time ns, channel id, payload

    def add_schema(name: str, encoding: str, data: bytes) -> int:
        sid = len(schemas) + 1
        schemas.append(_record(OP_SCHEMA, struct.pack("<H", sid) + _s(name) + _s(encoding) + struct.pack("<I", len(data)) + data))
        return sid

    def add_channel(schema_id: int, topic: str, encoding: str, metadata: dict[str, str]) -> int:
        cid = len(chans) + 1
        chans.append(_record(OP_CHANNEL, struct.pack("<HH", cid, schema_id) + _s(topic) + _s(encoding) + _map(metadata)))
        return cid

    for topic, names in topic_fields(list(channels), groups).items():
        message = topic.title()
        sid = add_schema(f"twin.rig.{message}", "protobuf", proto_schema("twin.rig", message, names))
        cid = add_channel(sid, f"/rig/{topic}", "protobuf", {"units": json.dumps({k: unit_of(k) for k in names})})
        streams.append(_protobuf_stream(cid, [np.asarray(channels[k], dtype=float) for k in names]))
    if "rig3d" in groups and all(k in channels for k in ("xd_m", "xs_m")):
        geometry = load_geometry()
        sid = add_schema("foxglove.FrameTransform", "jsonschema", json.dumps(FRAME_TRANSFORM_SCHEMA).encode())
        cid = add_channel(sid, "/rig/tf", "json", {"frames": "world -> table, world -> carrier"})
        for body in ("table", "carrier"):
            payload = FrameTransformsJson(body, geometry.bodies[body][:2], geometry.body_z(body, channels), ns)
            streams.append(_bytes_stream(cid, payload.width, payload))
        sid = add_schema("foxglove.SceneUpdate", "jsonschema", json.dumps(SCENE_UPDATE_SCHEMA).encode())
        cid = add_channel(sid, "/rig/scene", "json", {})
        sparse.append((0, cid, json.dumps(_scene_update(geometry), separators=(",", ":")).encode()))
    if "events" in groups:
        sid = add_schema("twin.Event", "jsonschema", json.dumps(EVENT_SCHEMA).encode())
        cid = add_channel(sid, "/rig/events", "json", {})
        for e in result.events:
            sparse.append((int(round(e.time_s * 1e9)), cid, json.dumps({"time_s": e.time_s, "name": e.name, "detail": e.detail, "terminal": e.terminal}).encode()))
    sparse.sort(key=lambda m: m[0])
    sparse_records = [_record(OP_MESSAGE, struct.pack("<HIQQ", cid, i, lt, lt) + payload) for i, (lt, cid, payload) in enumerate(sparse)]
    # a sparse message goes before the first sample row at or after its time
    sparse_pos = np.searchsorted(ns, np.array([m[0] for m in sparse], dtype=np.uint64), side="left")

    if streams and n:
        dtype, template, stream_offsets = _row_dtype(streams)
        width = dtype.itemsize
    else:
        template, stream_offsets, width = None, [], 0
    n_dense = n if width else 0
    rows_per_chunk = max(1, CHUNK_BYTES // width) if width else 1
    bounds = list(range(0, n_dense, rows_per_chunk)) + [n_dense] if n_dense else [0, 0]

    tmp = path.with_name(path.name + ".part")
    counts: dict[int, int] = {cid: 0 for cid in range(1, len(chans) + 1)}
    chunk_indexes: list[bytes] = []
    chunk_times: list[int] = []
    with open(tmp, "wb") as fh, ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        out = _File(fh)
        out.write(MAGIC)
        out.write(_record(OP_HEADER, _s(PROFILE) + _s(LIBRARY)))
        for rec in schemas + chans:
            out.write(rec)
        start = out.write(_record(OP_METADATA, _s("twin") + _map(_metadata(loaded, result, config))))
        metadata_indexes = [_record(OP_METADATA_INDEX, struct.pack("<QQ", start, out.offset - start) + _s("twin"))]

        # chunks of ~CHUNK_BYTES of sample rows, the sparse messages inserted at their time;
        # built, compressed (in threads) and written a block of CHUNKS_PER_BLOCK chunks at a time
        ranges = [(bounds[i], bounds[i + 1], i == len(bounds) - 2) for i in range(len(bounds) - 1)]
        for block in range(0, len(ranges), CHUNKS_PER_BLOCK):
            part = ranges[block:block + CHUNKS_PER_BLOCK]
            lo, hi = part[0][0], part[-1][1]
            flat = memoryview(_sample_rows(streams, template, ns, lo, hi).view(np.uint8).reshape(-1)) if hi > lo else memoryview(b"")
            chunks = []  # (data, {channel: [entries (m, 2)]}, t0, t1)
            for a, b, last in part:
                take = [j for j in range(len(sparse)) if a <= sparse_pos[j] < b or (last and sparse_pos[j] >= b)]
                if b == a and not take:
                    continue
                pieces, cursor, extra = [], a, 0
                index: dict[int, list[np.ndarray]] = {}
                sp_rows, sp_extra = [], []
                for j in take:
                    p = min(int(sparse_pos[j]), b)
                    if p > cursor:
                        pieces.append(flat[(cursor - lo) * width:(p - lo) * width])
                        cursor = p
                    lt, cid, _ = sparse[j]
                    index.setdefault(cid, []).append(np.array([[lt, (p - a) * width + extra]], dtype="<u8"))
                    pieces.append(sparse_records[j])
                    extra += len(sparse_records[j])
                    sp_rows.append(p)
                    sp_extra.append(extra)
                if b > cursor:
                    pieces.append(flat[(cursor - lo) * width:(b - lo) * width])
                data = pieces[0] if len(pieces) == 1 else b"".join(pieces)
                if b > a:
                    r = np.arange(a, b)
                    base = (r - a) * width
                    if sp_rows:
                        base = base + np.r_[0, np.array(sp_extra, dtype=np.int64)][np.searchsorted(np.array(sp_rows), r, side="right")]
                    for k, st in enumerate(streams):
                        entries = np.empty((b - a, 2), dtype="<u8")
                        entries[:, 0] = ns[a:b]
                        entries[:, 1] = base + stream_offsets[k]
                        index.setdefault(st.channel_id, []).append(entries)
                times = ([int(ns[a]), int(ns[b - 1])] if b > a else []) + [sparse[j][0] for j in take]
                chunks.append((data, index, min(times), max(times)))
            for (data, index, t0, t1), (crc, compressed) in zip(chunks, pool.map(_compress, [c[0] for c in chunks])):
                chunk_times += [t0, t1]
                head = struct.pack("<QQQI", t0, t1, len(data), crc) + _s("zstd") + struct.pack("<Q", len(compressed))
                chunk_start = out.write(struct.pack("<BQ", OP_CHUNK, len(head) + len(compressed)) + head)
                out.write(compressed)
                chunk_length = out.offset - chunk_start
                index_start = out.offset
                offsets = []
                for cid in sorted(index):
                    entries = index[cid][0]
                    if len(index[cid]) > 1:
                        entries = np.concatenate(index[cid])
                        entries = entries[np.argsort(entries[:, 1], kind="stable")]
                    counts[cid] += len(entries)
                    body = entries.tobytes()
                    offsets.append(struct.pack("<HQ", cid, out.write(struct.pack("<BQHI", OP_MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)) + body)))
                offsets_map = b"".join(offsets)
                chunk_indexes.append(_record(OP_CHUNK_INDEX, struct.pack("<QQQQI", t0, t1, chunk_start, chunk_length, len(offsets_map)) + offsets_map
                                             + struct.pack("<Q", out.offset - index_start) + _s("zstd") + struct.pack("<QQ", len(compressed), len(data))))
            del flat, chunks
        out.write(_record(OP_DATA_END, struct.pack("<I", out.crc)))

        # summary section: schemas, channels, statistics, metadata index, chunk indexes; then summary offsets
        summary_start = out.offset
        summary = bytearray()
        group_offsets = []
        all_times = chunk_times
        counts_map = b"".join(struct.pack("<HQ", cid, c) for cid, c in counts.items())
        statistics = _record(OP_STATISTICS, struct.pack("<QHIIIIQQI", sum(counts.values()), len(schemas), len(chans), 0, len(metadata_indexes), len(chunk_indexes),
                                                        min(all_times, default=0), max(all_times, default=0), len(counts_map)) + counts_map)
        for op, records in ((OP_SCHEMA, schemas), (OP_CHANNEL, chans), (OP_STATISTICS, [statistics]), (OP_METADATA_INDEX, metadata_indexes), (OP_CHUNK_INDEX, chunk_indexes)):
            if records:
                group_offsets.append((op, summary_start + len(summary), sum(map(len, records))))
                for rec in records:
                    summary += rec
        summary_offset_start = summary_start + len(summary)
        for op, start, length in group_offsets:
            summary += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length))
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        fh.write(bytes(summary))
        fh.write(footer_head + struct.pack("<I", zlib.crc32(footer_head, zlib.crc32(summary))))
        fh.write(MAGIC)
    os.replace(tmp, path)
    return path


def _metadata(loaded, result, config: RecordConfig) -> dict[str, str]:
    s = loaded.scenario
    from ..scenario import dump_resolved

    return {
        "scenario_name": s.name,
        "scenario_toml": loaded.text,
        "scenario_resolved_json": json.dumps(dump_resolved(loaded), default=str),
        "model": s.physics.model,
        "controller": s.controller.type,
        "twin_version": __version__,
        "mujoco_version": mujoco.__version__,
        "status": result.status,
        "sim_time_s": repr(float(result.sim_time_s)),
        "logging_rate_hz": repr(s.controller.rate / config.decimation(s.controller.rate)),
        "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
