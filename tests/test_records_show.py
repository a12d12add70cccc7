"""``twin records show`` and ``twin records map`` (issue 27 item 4): what a record holds, in every format, and a
starter channel map guessed from its channels' names and units."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.test_rig_description import _cli
from twin.measured import load_map
from twin.measured.inventory import guess

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "examples" / "records"


@pytest.mark.parametrize("suffix", ["csv", "mf4", "tdms", "rsp", "parquet"])
def test_records_show_lists_every_channel_with_its_unit_rate_and_range(suffix):
    code, out, err = _cli("records", "show", str(RECORDS / f"synthetic_sweep.{suffix}"))
    assert code == 0, err
    for name, unit, rate in (("Xd_table", "in", "500 Hz"), ("Xs_sensor", "V", "500 Hz"), ("Pr", "psi", "Hz"), ("valve_cmd", "V", "500 Hz")):
        line = next(row for row in out.splitlines() if row.strip().startswith(name + " "))
        assert f" {unit} " in line and rate in line, line  # the pressures at 250 Hz where the format keeps several time bases
    assert "what the file says:" in out and "synthetic: true" in out.lower()


def test_records_map_guesses_the_quantities_and_writes_a_map_that_loads(tmp_path):
    out = tmp_path / "starter.toml"
    code, said, err = _cli("records", "map", str(RECORDS / "synthetic_step.csv"), "--out", str(out))
    assert code == 0, err
    channels = load_map(out).channels
    assert {q: spec.channel for q, spec in channels.items()} == {
        "xd": "Xd_table",
        "xs": "Xs_sensor",
        "xr": "Xr",
        "ps": "Ps_sensor",
        "pr": "Pr",
        "valve_voltage": "valve_cmd",
        "as": "As_carrier",
    }
    assert 'sensitivity = "0.016 V/psi"' in out.read_text() and "check every guess" in said


@pytest.mark.parametrize(
    "name, unit, quantity",
    [("As_carrier", "m/s^2", "as"), ("Body_FL", "mm", "xs"), ("bag pressure", "kPa", "ps"), ("tank", "psi", "pr"), ("time", "s", None)],
)
def test_a_guess_reads_the_words_of_a_name_and_its_unit(name, unit, quantity):
    assert guess(name, unit) == quantity


@pytest.mark.parametrize("content", [b"", b"\x00\xff junk", b"a,b\n1,2\n"], ids=["empty", "junk", "three cells"])
def test_a_record_that_cannot_be_read_is_one_line(tmp_path, content):
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    code, _, err = _cli("records", "show", str(path))
    assert code == 2 and err.count("\n") == 1 and str(path) in err, err


def _bad_records(folder: Path) -> dict[str, Path]:
    """The issue's bad record files: empty, truncated, three rows, junk bytes with a supported extension, a channel of NaN."""
    sweep = (RECORDS / "synthetic_sweep.csv").read_text().splitlines()
    header = next(i for i, line in enumerate(sweep) if not line.startswith("#"))
    column = sweep[header].split(",").index(next(c for c in sweep[header].split(",") if c.startswith("Xs_sensor")))
    nan_rows = [sweep[header]] + [",".join("nan" if k == column else v for k, v in enumerate(row.split(","))) for row in sweep[header + 1 :]]
    files = {
        "empty.mf4": b"",
        "truncated.mf4": (RECORDS / "synthetic_sweep.mf4").read_bytes()[:5000],
        "truncated.parquet": (RECORDS / "synthetic_sweep.parquet").read_bytes()[:-4000],
        "three_rows.csv": ("\n".join(sweep[: header + 4]) + "\n").encode(),
        "junk.tdms": bytes(range(256)) * 8,
        "junk.rsp": b"\x00\x01 not an RPC-III file" * 50,
        "nan_channel.csv": ("\n".join(nan_rows) + "\n").encode(),
    }
    for name, data in files.items():
        (folder / name).write_bytes(data)
    return {name: folder / name for name in files}


@pytest.mark.parametrize("command", ["records show", "replay", "fit"])
def test_a_bad_record_file_is_one_line_naming_it_exit_2_for_every_command(tmp_path, command):
    bad = _bad_records(tmp_path)
    the_map = str(RECORDS / "synthetic.map.toml")
    for name, path in bad.items():
        if command == "records show" and name in ("nan_channel.csv", "three_rows.csv"):
            continue  # readable files, listed as they are (three samples; a channel's non-finite samples counted)
        out = tmp_path / f"out_{name}"
        args = {
            "records show": ["records", "show", str(path)],
            "replay": ["replay", str(path), "--map", the_map, "--out", str(out)],
            "fit": ["fit", str(path), "--map", the_map, "--params", "rig.spring.bag_damping", "--out", str(out)],
        }[command]
        code, _, err = _cli(*args)
        assert code == 2 and err.count("\n") == 1 and name in err, (name, err)
        assert not out.exists(), name
