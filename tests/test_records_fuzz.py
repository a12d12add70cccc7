"""Property-based tests of bad record input (Hypothesis, the profiles of tests/conftest.py): whatever a channel map
or a CSV record holds, loading and applying it either succeeds or raises one RecordError line, never another
exception (the command line shows a RecordError as one line and exits 2)."""

from __future__ import annotations

import string
import tempfile
from pathlib import Path

import numpy as np
import tomli_w
from hypothesis import given
from hypothesis import strategies as st

from tests.test_rig_description import _cli
from twin.measured import RecordError, read_record
from twin.measured.channel_map import CHANNEL_KEYS, QUANTITIES, TOP_KEYS, from_dict, loads

FOLDER = Path(tempfile.mkdtemp(prefix="twin-records-fuzz-"))
T = np.arange(200) / 500.0
GOOD = FOLDER / "good.csv"
GOOD.write_text("time [s],Xd [in],Ps [V]\n" + "".join(f"{t!r},{0.3 * np.sin(9 * t)!r},{0.9 + 0.1 * np.cos(7 * t)!r}\n" for t in T.tolist()))
UNITS = [
    "",
    "in",
    "mm",
    "m",
    "psi",
    "psig",
    "bar",
    "V",
    "mV",
    "V/in",
    "V/psi",
    "s",
    "ms",
    "Hz",
    "kHz",
    "m/s^2",
    "g0",
    "furlong",
    "°C",
    "%",
    "1/0",
    "in**0.5",
]

numbers = st.one_of(st.integers(-(10**30), 10**30), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, -1, 1e-300, 1e300]))
quantities = st.builds(
    lambda n, u: f"{n} {u}".strip(), st.one_of(st.integers(-1000, 1000), st.floats(-1e6, 1e6, allow_nan=False)), st.sampled_from(UNITS)
)
texts = st.one_of(st.text(max_size=12), st.sampled_from(["Xd", "Ps", "time", "gauge", "absolute", "nope"]))
scalars = st.one_of(numbers, quantities, texts, st.booleans())
values = st.recursive(
    scalars, lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(CHANNEL_KEYS), inner, max_size=3)), max_leaves=6
)
channel_tables = st.one_of(
    st.fixed_dictionaries(
        {"channel": st.one_of(st.sampled_from(["Xd", "Ps", "Xs", ""]), scalars)},
        optional={
            k: st.one_of(quantities, st.sampled_from(["gauge", "absolute", "in", "psi", "0.016 V/psi", "0.2 V/in"]), values) for k in CHANNEL_KEYS[1:]
        },
    ),
    values,
)
maps = st.fixed_dictionaries(
    {"channels": st.one_of(st.dictionaries(st.sampled_from([*QUANTITIES, "xq", "as "]), channel_tables, max_size=3), values)},
    optional={k: st.one_of(quantities, values, st.lists(quantities, min_size=2, max_size=2)) for k in TOP_KEYS if k != "channels"},
)


def _one_line_or_ok(run) -> None:
    try:
        run()
    except RecordError as err:
        assert "\n" not in str(err) and str(err).strip()


@given(maps)
def test_any_map_table_loads_or_is_one_line(table):
    _one_line_or_ok(lambda: from_dict(table, "fuzz.toml"))


@given(maps)
def test_any_map_applied_to_a_good_record_works_or_is_one_line(table):
    def run():
        text = tomli_w.dumps(table)  # as a file would hold it (NaN and huge integers as TOML writes them)
        loads(text, "fuzz.toml").apply(read_record(GOOD), rate=500.0)

    try:
        tomli_w.dumps(table)
    except (TypeError, ValueError):  # not representable in TOML (e.g. mixed nesting): not a file anyone can write
        return
    _one_line_or_ok(run)


@given(st.text(max_size=200))
def test_any_map_text_loads_or_is_one_line(text):
    _one_line_or_ok(lambda: loads(text, "fuzz.toml"))


cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-5, 5).map(str),
    st.sampled_from(["", "nan", " ", "1e999", "-", "0x10", "1,5", '"2"', "é"]),
    st.text(alphabet=string.printable, max_size=5),
)
headers = st.lists(
    st.sampled_from(["time", "time [s]", "t (ms)", "Xd [in]", "Xd", "Ps [V]", "Ps", "Xd [furlong]", "", "x [", "time"]), min_size=1, max_size=4
)


@given(headers, st.lists(st.lists(cells, min_size=1, max_size=4), max_size=40), st.sampled_from([",", ";", "\t"]), st.booleans())
def test_any_csv_reads_and_maps_or_is_one_line(header, rows, delimiter, sorted_time):
    lines = [delimiter.join(header)]
    for i, row in enumerate(rows):
        if sorted_time and row:
            row = [repr(i / 500.0), *row[1:]]
        lines.append(delimiter.join(row))
    path = FOLDER / "fuzz.csv"
    path.write_text("\n".join(lines) + "\n")
    _one_line_or_ok(lambda: loads('[channels.xd]\nchannel = "Xd"\nunit = "in"\n', "m.toml").apply(read_record(path), rate=1000.0))


RECORDS = Path(__file__).resolve().parent.parent / "examples" / "records"
SHIPPED = {suffix: (RECORDS / f"synthetic_sweep.{suffix}").read_bytes() for suffix in ("csv", "mf4", "parquet", "rsp", "tdms")}
"""A good file of every format the twin reads, to damage."""


def _damaged(suffix: str, keep: float, flips: list[tuple[float, int]]) -> Path:
    """The shipped ``suffix`` record cut to ``keep`` of its length with bytes overwritten at ``flips`` (position share, byte)."""
    data = bytearray(SHIPPED[suffix][: int(len(SHIPPED[suffix]) * keep)])
    for where, byte in flips:
        if data:
            data[int(where * (len(data) - 1))] = byte
    path = FOLDER / f"damaged.{suffix}"
    path.write_bytes(bytes(data))
    return path


damage = (st.sampled_from(sorted(SHIPPED)), st.floats(0.0, 1.0), st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=6))


@given(*damage)
def test_any_damaged_record_of_any_format_reads_or_is_one_line(suffix, keep, flips):
    """Truncated anywhere, bytes overwritten anywhere: every reader (replay, fit and records show read through it)
    gives a record or one RecordError line, never another exception."""
    path = _damaged(suffix, keep, flips)
    _one_line_or_ok(lambda: read_record(path))


@given(*damage)
def test_twin_records_show_of_any_damaged_record_is_a_listing_or_one_line_naming_the_file(suffix, keep, flips):
    path = _damaged(suffix, keep, flips)
    code, out, err = _cli("records", "show", str(path))
    assert code in (0, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1 and str(path) in err, err
    else:
        assert str(path) in out or path.name in out
