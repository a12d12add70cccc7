"""Recordings (twin.files.record): Rerun .rrd and MCAP written from a finished run, read back, checked.

The runs are short (a few seconds of simulated time). The tests wire the
pipeline themselves (load -> Simulation.run -> write_recordings), so they do
not depend on the command line.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from twin.files.record import MCAP_NAME, RRD_NAME, RecordConfig, read_mcap_channels, view, write_recordings
from twin.files.record.geometry import load_geometry
from twin.files.record.readback import read_mcap_json, read_mcap_metadata, read_rrd_channels, read_rrd_entities
from twin.files.record.viewer import open_command, spawn_unavailable_reason
from twin.run.simulation import Simulation
from twin.scenario import load
from twin.scenario.record_table import GROUPS

REPO = Path(__file__).resolve().parent.parent
DEFAULT = REPO / "scenarios" / "default.toml"
INCH = 0.0254


def short(duration: str) -> list[str]:
    """Overrides for a short run of the default scenario."""
    return [f"duration='{duration}'", "settle_time='0 s'"]


RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))

SINE_CLOSED = """
name = "sine_closed"
duration = "4 s"
[excitation]
type = "sine"
amplitude = "1 in"
frequency = "11 rad/s"
ramp_time = "0.5 s"
[controller]
type = "closed"
"""


def run_and_record(folder: Path, scenario: Path, overrides: list[str], config: RecordConfig | None = None, *, interrupt_at: float | None = None):
    """Load, run (optionally raising KeyboardInterrupt, as Ctrl-C does, once t >= interrupt_at), record."""
    loaded = load(scenario, overrides)
    sim = Simulation(loaded)
    if interrupt_at is not None:
        update = sim.controller.update

        def interrupted_update(t, *args):
            if t >= interrupt_at:
                raise KeyboardInterrupt
            return update(t, *args)

        sim.controller.update = interrupted_update
    result = sim.run(progress=False)
    folder.mkdir(parents=True, exist_ok=True)
    written = write_recordings(folder, loaded, result, config)
    return loaded, result, written


def rrd_verify(path: Path) -> str:
    proc = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    return text


def mcap_check(path: Path) -> str:
    proc = subprocess.run([RERUN, "mcap", "check", str(path)], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert "error" not in text.lower(), text
    rows = [line for line in text.splitlines() if line.strip().split(" ")[0] in ("ok", "warn", "error", "fail")]
    assert rows and all(line.startswith("ok") for line in rows), text
    return text


def assert_files_valid(folder: Path) -> None:
    assert "1 file verified without error" in rrd_verify(folder / RRD_NAME)
    mcap_check(folder / MCAP_NAME)
    assert not list(folder.glob("*.part"))


def check_mcap_structure(path: Path) -> None:
    """Strict reading: CRCs, statistics, and every message index entry pointing at its message."""
    import zstandard
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        n = sum(1 for _ in reader.iter_messages(log_time_order=False))
        summary = reader.get_summary()
        assert summary.statistics.message_count == n
        assert sum(summary.statistics.channel_message_counts.values()) == n
        assert summary.statistics.chunk_count == len(summary.chunk_indexes)
        assert summary.statistics.metadata_count == len(summary.metadata_indexes) == 1
        indexed = 0
        for ci in summary.chunk_indexes:
            fh.seek(ci.chunk_start_offset)
            op, length = struct.unpack("<BQ", fh.read(9))
            assert op == 0x06 and 9 + length == ci.chunk_length
            body = fh.read(length)
            k = 28 + 4 + len(b"zstd")
            records = zstandard.ZstdDecompressor().decompress(body[k + 8 :], max_output_size=ci.uncompressed_size)
            assert len(records) == ci.uncompressed_size
            for cid, offset in ci.message_index_offsets.items():
                fh.seek(offset)
                op, length = struct.unpack("<BQ", fh.read(9))
                assert op == 0x07
                body = fh.read(length)
                channel, size = struct.unpack_from("<HI", body)
                assert channel == cid
                entries = np.frombuffer(body[6 : 6 + size], dtype="<u8").reshape(-1, 2)
                assert np.all(np.diff(entries[:, 0].astype(np.int64)) >= 0)
                for log_time, at in entries[:: max(1, len(entries) // 50)]:  # a sample of entries
                    op, _, ch, _, lt = struct.unpack_from("<BQHIQ", records, int(at))
                    assert (op, ch, lt) == (0x05, cid, log_time)
                indexed += len(entries)
        assert indexed == n


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("default_run")
    loaded, result, written = run_and_record(folder, DEFAULT, short("3 s"))
    return folder, loaded, result, written


@pytest.fixture(scope="module")
def sine_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scenarios") / "sine_closed.toml"
    path.write_text(SINE_CLOSED)
    return path


# --------------------------------------------------------------------------- config
def test_record_config_defaults_and_validation():
    c = RecordConfig()
    assert c.rerun and c.mcap and c.rate is None and c.decimation(1000.0) == 1
    assert c.mcap_groups == list(GROUPS) and set(c.rerun_groups) == set(GROUPS) - {"gas"}
    assert RecordConfig(rate="250 Hz").decimation(1000.0) == 4
    assert RecordConfig(rate="1 kHz").rate == 1000.0
    assert RecordConfig(groups=["pressures", "pressures", "rig3d"]).groups == ["pressures", "rig3d"]
    with pytest.raises(ValueError, match="record.rate"):
        RecordConfig(rate="300 Hz").decimation(1000.0)
    with pytest.raises(ValueError, match="record.rate"):
        RecordConfig(rate="2 kHz").decimation(1000.0)
    for bad in ({"rate": 0}, {"rate": "5 m"}, {"groups": ["plots"]}, {"colour": True}):
        with pytest.raises(ValidationError):
            RecordConfig(**bad)


# --------------------------------------------------------------------------- round trips
def test_files_written_and_valid(default_run):
    folder, _, _, written = default_run
    assert [p.name for p in written] == [RRD_NAME, MCAP_NAME]
    assert_files_valid(folder)
    check_mcap_structure(folder / MCAP_NAME)


def test_mcap_round_trip(default_run):
    folder, loaded, result, _ = default_run
    back = read_mcap_channels(folder / MCAP_NAME)
    assert set(back) == set(result.channels)  # every channel, the carrier acceleration included
    np.testing.assert_allclose(back["t_s"], result.channels["t_s"], rtol=0, atol=1e-9)
    for name, values in result.channels.items():
        if name != "t_s":
            np.testing.assert_array_equal(back[name], values, err_msg=name)  # doubles: exact
    meta = read_mcap_metadata(folder / MCAP_NAME)
    assert meta["scenario_toml"] == loaded.text
    assert meta["model"] == loaded.scenario.physics.model
    assert meta["twin_version"] == __import__("twin").__version__


def test_mcap_transforms_and_scene(default_run):
    folder, _, result, _ = default_run
    geometry = load_geometry()
    tf = read_mcap_json(folder / MCAP_NAME, "/rig/tf")
    assert len(tf) == 2 * 301  # the 3D rig at 100 Hz by default: every 10th of the 3001 samples
    for body, channel in (("table", "xd_m"), ("carrier", "xs_m")):
        msgs = [(t, m) for t, m in tf if m["child_frame_id"] == body]
        z = np.array([m["translation"]["z"] for _, m in msgs])
        np.testing.assert_allclose(z, geometry.bodies[body][2] + result.channels[channel][::10], atol=1e-9)
        t = np.array([m["timestamp"]["sec"] + m["timestamp"]["nsec"] * 1e-9 for _, m in msgs])
        np.testing.assert_allclose(t, result.channels["t_s"][::10], atol=1e-9)
        assert all(m["parent_frame_id"] == "world" and m["rotation"]["w"] == 1 for _, m in msgs)
    ((t0, scene),) = read_mcap_json(folder / MCAP_NAME, "/rig/scene")
    assert t0 == 0.0 and {e["frame_id"] for e in scene["entities"]} == {"world", "table", "carrier"}


def test_rrd_round_trip(default_run):
    folder, _, result, _ = default_run
    back = read_rrd_channels(folder / RRD_NAME)
    expected = {
        "xd_cmd_m",
        "xd_m",
        "xs_m",
        "xr_m",
        "ps_pa",
        "pr_pa",
        "valve_voltage_v",
        "valve_opening",
        "sensor_xs_v",
        "sensor_xd_v",
        "sensor_ps_v",
        "spring_force_n",
        "shaker_force_n",
        "xr_dot_m_s",
        "as_m_s2",
    }
    assert expected <= set(back)
    assert not {"ts_k", "ms_kg", "mdot_kg_s"} & set(back)  # gas states: MCAP only by default
    np.testing.assert_allclose(back["t_s"], result.channels["t_s"], rtol=0, atol=1e-9)
    for name in expected:  # Scalars are float64: exact up to the display scaling
        np.testing.assert_allclose(back[name], result.channels[name], rtol=1e-12, atol=1e-300, err_msg=name)
    ents = read_rrd_entities(folder / RRD_NAME)
    geometry = load_geometry()
    for body, channel in (("table", "xd_m"), ("carrier", "xs_m")):  # the 3D rig at 100 Hz by default
        np.testing.assert_allclose(ents[f"/rig/{body}"]["sim_time"], result.channels["t_s"][::10], rtol=0, atol=1e-9)
        z = ents[f"/rig/{body}"]["Transform3D:translation"][:, 2]  # float32
        np.testing.assert_allclose(z, geometry.bodies[body][2] + result.channels[channel][::10], rtol=0, atol=1e-6)
    length = ents["/rig/air_spring"]["Cylinders3D:lengths"][:, 0]
    np.testing.assert_allclose(length, 4 * INCH + result.channels["xr_m"][::10], rtol=0, atol=1e-6)
    valve = ents["/rig/frame/valve"]
    assert "Boxes3D:colors" not in valve["static"]  # a static colour would hide the temporal one
    assert len(valve["Boxes3D:colors"]) >= 2


def test_rrd_has_blueprint_and_properties(default_run):
    from rerun.chunk import RrdReader

    folder, loaded, _, _ = default_run
    reader = RrdReader(str(folder / RRD_NAME))
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    props = read_rrd_entities(folder / RRD_NAME)["/__properties/twin"]["static"]
    assert props["scenario_toml"] == [loaded.text]


def test_logging_rate_and_groups(tmp_path):
    config = RecordConfig(rate="250 Hz", groups=["pressures", "events"])
    _, result, _ = run_and_record(tmp_path, DEFAULT, short("1 s"), config)
    back = read_mcap_channels(tmp_path / MCAP_NAME)
    assert set(back) == {"t_s", "ps_pa", "pr_pa"}
    np.testing.assert_array_equal(back["ps_pa"], result.channels["ps_pa"][::4])
    np.testing.assert_allclose(np.diff(back["t_s"]), 0.004, atol=1e-9)
    rrd = read_rrd_channels(tmp_path / RRD_NAME)
    assert set(rrd) == {"t_s", "ps_pa", "pr_pa"}
    assert "/rig/table" not in read_rrd_entities(tmp_path / RRD_NAME)
    assert_files_valid(tmp_path)


def test_acceleration_group_alone(tmp_path):
    """The carrier acceleration (in both recordings by default): exact in both when its group is the only one listed."""
    _, result, _ = run_and_record(tmp_path, DEFAULT, short("0.5 s"), RecordConfig(groups=["acceleration"]))
    for back in (read_mcap_channels(tmp_path / MCAP_NAME), read_rrd_channels(tmp_path / RRD_NAME)):
        assert set(back) == {"t_s", "as_m_s2"}
        np.testing.assert_array_equal(back["as_m_s2"], result.channels["as_m_s2"])
    assert_files_valid(tmp_path)


def test_only_one_file(tmp_path):
    _, _, written = run_and_record(tmp_path, DEFAULT, short("0.5 s"), RecordConfig(rerun=False))
    assert written == [tmp_path / MCAP_NAME] and not (tmp_path / RRD_NAME).exists()


# --------------------------------------------------------------------------- runs cut short
def test_interlock_run_records_up_to_the_stop(tmp_path, sine_file):
    _, result, _ = run_and_record(tmp_path, sine_file, ["rig.spring.max_pressure_gauge='58 psi'"])
    assert result.status == "interlock" and result.events[-1].name == "spring_overpressure"
    assert_files_valid(tmp_path)
    check_mcap_structure(tmp_path / MCAP_NAME)
    back = read_mcap_channels(tmp_path / MCAP_NAME)
    np.testing.assert_array_equal(back["ps_pa"], result.channels["ps_pa"])
    assert back["t_s"][-1] == pytest.approx(result.sim_time_s) and result.sim_time_s < 1.0
    events = read_mcap_json(tmp_path / MCAP_NAME, "/rig/events")
    assert events[-1][1]["name"] == "spring_overpressure" and events[-1][1]["terminal"] is True
    assert events[-1][0] == pytest.approx(result.events[-1].time_s)
    log = read_rrd_entities(tmp_path / RRD_NAME)["/events"]
    assert any("spring_overpressure" in text[0] for text in log["TextLog:text"])
    assert read_mcap_metadata(tmp_path / MCAP_NAME)["status"] == "interlock"
    rrd = read_rrd_channels(tmp_path / RRD_NAME)
    np.testing.assert_allclose(rrd["xr_m"], result.channels["xr_m"], rtol=1e-12, atol=1e-300)


def test_interrupted_run_records_up_to_the_stop(tmp_path):
    _, result, _ = run_and_record(tmp_path, DEFAULT, short("5 s"), interrupt_at=1.2)
    assert result.status == "interrupted"
    assert_files_valid(tmp_path)
    back = read_mcap_channels(tmp_path / MCAP_NAME)
    assert len(back["t_s"]) == len(result.channels["t_s"]) and back["t_s"][-1] == pytest.approx(1.199)
    assert read_mcap_json(tmp_path / MCAP_NAME, "/rig/events")[-1][1]["name"] == "interrupted"


def test_run_stopped_before_the_first_sample(tmp_path):
    _, result, _ = run_and_record(tmp_path, DEFAULT, short("1 s"), interrupt_at=0.0)
    assert len(result.channels["t_s"]) == 0
    assert_files_valid(tmp_path)
    assert len(read_mcap_channels(tmp_path / MCAP_NAME)["t_s"]) == 0


def test_sigint_mid_run_leaves_valid_files(tmp_path):
    """A real SIGINT to a process running the pipeline (as Ctrl-C on ``twin run``), sent from inside the stepping loop
    once 1 s is simulated, so it arrives while stepping however busy the machine is."""
    script = textwrap.dedent(f"""
        import os, signal
        import twin
        from twin.files.record import write_recordings

        def press_ctrl_c(t, total):
            if t >= 1.0:
                os.kill(os.getpid(), signal.SIGINT)

        run = twin.run_scenario({str(DEFAULT)!r}, overrides={short("600 s")!r}, progress=press_ctrl_c)
        write_recordings({str(tmp_path)!r}, run.loaded, run.result)
        print(run.status, run.result.sim_time_s, flush=True)
    """)
    proc = subprocess.run([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, timeout=300)
    status, sim_time = proc.stdout.split()
    assert proc.returncode == 0 and status == "interrupted" and 1.0 <= float(sim_time) < 1.2
    assert_files_valid(tmp_path)
    back = read_mcap_channels(tmp_path / MCAP_NAME)
    assert back["t_s"][-1] == pytest.approx(float(sim_time))


# --------------------------------------------------------------------------- size
def test_size_budget_extrapolated(tmp_path):
    """File size of the 60 s default run at 1 kHz, extrapolated from 2 s and 6 s runs: under 20 MB per file.

    (``benchmarks/record_cost.py`` measures the real 60 s run.)
    """
    sizes = {}
    for seconds in (2, 6):
        folder = tmp_path / str(seconds)
        run_and_record(folder, DEFAULT, short(f"{seconds} s"))
        sizes[seconds] = {name: os.path.getsize(folder / name) for name in (RRD_NAME, MCAP_NAME)}
    for name in (RRD_NAME, MCAP_NAME):
        per_second = (sizes[6][name] - sizes[2][name]) / 4
        at_60 = sizes[6][name] + 54 * per_second
        assert at_60 < 20e6, (name, at_60)  # issue 3: a 60 s default run stays under 20 MB per file


# --------------------------------------------------------------------------- viewer
def test_spawn_needs_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform.startswith("linux"):
        assert "no display" in spawn_unavailable_reason()
    monkeypatch.setenv("DISPLAY", ":0")
    assert spawn_unavailable_reason() is None  # rerun is installed with the package


def test_view_prints_the_command_without_a_display(default_run, monkeypatch, capsys):
    folder = default_run[0]
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("must not start a viewer"))
    if sys.platform.startswith("linux"):
        assert view(folder) == 0
        assert f"  where a display is: {open_command(folder / RRD_NAME)}" in capsys.readouterr().out.splitlines()


def test_view_opens_the_recording_with_a_display(default_run, monkeypatch):
    folder = default_run[0]
    monkeypatch.setenv("DISPLAY", ":0")
    started = []
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, **k: started.append(cmd))
    assert view(folder) == 0 and view(folder / RRD_NAME) == 0
    assert started[0][1:] == [str(folder / RRD_NAME)] and Path(started[0][0]).name.startswith("rerun")


def test_open_in_viewer_without_a_rerun_command(tmp_path, monkeypatch, capsys):
    from twin.files.record import viewer

    monkeypatch.setattr(viewer, "rerun_executable", lambda: None)
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("must not start a viewer"))
    assert viewer.open_in_viewer(tmp_path / RRD_NAME) is False
    assert "no rerun command found" in capsys.readouterr().err


def test_view_without_recording(tmp_path):
    assert view(tmp_path) == 2


def test_open_command_quotes_paths():
    assert open_command(Path("runs/a b/recording.rrd")) == "rerun 'runs/a b/recording.rrd'"


# --------------------------------------------------------------------------- wiring (skipped until cli/scenario use twin.files.record)
def test_scenario_record_section():
    from twin.scenario import Scenario, ScenarioError

    if "record" not in Scenario.model_fields:
        pytest.skip("[record] is not wired into twin.scenario yet")
    loaded = load(DEFAULT, ["record.rate='250 Hz'", "record.groups=['pressures', 'events']", "record.rerun=false"])
    config = loaded.scenario.record
    assert config.decimation(loaded.scenario.controller.rate) == 4 and config.groups == ["pressures", "events"] and not config.rerun
    with pytest.raises(ScenarioError, match="record.rate"):
        load(DEFAULT, ["record.rate='300 Hz'"])
    with pytest.raises(ScenarioError, match="record"):
        load(DEFAULT, ["record.colour=true"])


def test_cli_records_by_default(tmp_path, monkeypatch, capsys):
    from twin import cli

    run_parser = cli.build_parser()._subparsers._group_actions[0].choices["run"]
    if "--no-record" not in run_parser.format_help():
        pytest.skip("twin run --no-record is not wired yet")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    args = ["run", str(DEFAULT), "--set", "duration='1 s'", "--set", "settle_time='0 s'"]
    cli.main(args + ["--out", str(tmp_path / "a"), "--spawn"])
    assert_files_valid(tmp_path / "a")
    assert "no display" in capsys.readouterr().err
    cli.main(args + ["--out", str(tmp_path / "b"), "--no-record"])
    assert not (tmp_path / "b" / RRD_NAME).exists() and not (tmp_path / "b" / MCAP_NAME).exists()
    assert cli.main(["view", str(tmp_path / "a")]) == 0
    assert "rerun " in capsys.readouterr().out


def test_frame_transform_json_is_fixed_width_and_exact():
    from twin.files.record.mcap_log import FrameTransformsJson

    z = np.array([0.475, -0.0123456789, 12.5, -3.0, 0.0, -4e-10, 1e-9, -123.000000001, 9.9999999999, np.nan])
    ns = np.array([0, 1_000_000, 999_999_999, 5_000_000_000, 60_000_000_000, 7, 123_456_789_012, 10, 11, 12], dtype=np.uint64)
    make = FrameTransformsJson("table", np.array([0.0, 0.1]), z, ns)
    rows = np.concatenate([make(0, 4), make(4, len(z))])
    assert rows.shape == (len(z), make.width)
    for row, zz, t in zip(rows, np.nan_to_num(z), ns):
        msg = json.loads(row.tobytes())
        assert abs(msg["translation"]["z"] - zz) <= 5e-10 and msg["translation"]["y"] == 0.1
        assert msg["timestamp"]["sec"] * 10**9 + msg["timestamp"]["nsec"] == int(t)


def test_columnar_writer_is_generic_typed_and_chunked(tmp_path, monkeypatch):
    """The MCAP writer alone: protobuf schemas from column names and dtypes, several chunks, sparse messages between rows."""
    from twin.files.record import mcap_columnar
    from twin.files.record.readback import message_fields

    monkeypatch.setattr(mcap_columnar, "CHUNK_BYTES", 4000)  # many chunks, several blocks
    n = 5000
    ns = np.arange(n, dtype=np.uint64) * 1_000_000
    rng = np.random.default_rng(3)
    columns = {
        "a": rng.normal(size=n),
        "b": rng.normal(size=n).astype(np.float32),
        "c": rng.integers(-(2**40), 2**40, n),
        "d": rng.integers(0, 2**31, n).astype(np.uint32),
        "e": rng.integers(-(2**20), 2**20, n).astype(np.int32),
    }
    w = mcap_columnar.ColumnarMcapWriter(ns, library="test")
    w.add_columns("/x/typed", "pkg.sub.Typed", columns, {"note": "typed"})
    w.add_columns("/x/plain", "Plain", {"v": np.linspace(0, 1, n)})
    sid = w.add_schema("Note", "jsonschema", b"{}")
    cid = w.add_channel(sid, "/x/notes", "json", {})
    for t in (2.5, 0.0, 4.9995, 1e9):
        w.add_message(int(t * 1e9), cid, json.dumps({"t": t}).encode())
    w.add_metadata("meta", {"k": "v"})
    path = w.write(tmp_path / "generic.mcap")
    check_mcap_structure(path)
    back = read_mcap_channels(path)
    np.testing.assert_array_equal(back["t_s"], ns / 1e9)
    for name, values in {**columns, "v": np.linspace(0, 1, n)}.items():
        np.testing.assert_array_equal(back[name], values.astype(float))
    assert [m[1]["t"] for m in read_mcap_json(path, "/x/notes")] == [0.0, 2.5, 4.9995, 1e9]
    assert read_mcap_metadata(path, "meta") == {"k": "v"}
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    typed = next(s for s in summary.schemas.values() if s.name == "pkg.sub.Typed")
    assert message_fields(typed.data, "pkg.sub.Typed") == {1: ("a", 1), 2: ("b", 2), 3: ("c", 16), 4: ("d", 7), 5: ("e", 15)}
    with pytest.raises(TypeError, match="fixed-size protobuf"):
        mcap_columnar.ColumnarMcapWriter(ns, library="test").add_columns("/x/bad", "Bad", {"s": np.array(["x"] * n)})


def test_mcap_without_summary_reads_back(tmp_path):
    """A file whose footer names no summary section (e.g. written by another tool): schemas and channels from the records."""
    from mcap.reader import make_reader

    from twin.files.record import mcap_columnar

    n = 50
    ns = np.arange(n, dtype=np.uint64) * 1_000_000
    w = mcap_columnar.ColumnarMcapWriter(ns, library="test")
    w.add_columns("/x/plain", "Plain", {"v": np.linspace(0, 1, n)})
    cid = w.add_channel(w.add_schema("Note", "jsonschema", b"{}"), "/x/notes", "json", {})
    w.add_message(0, cid, b'{"t": 0.0}')
    path = w.write(tmp_path / "plain.mcap")
    data = bytearray(path.read_bytes())
    data[-37 + 9 : -37 + 29] = bytes(20)  # the footer record (before the closing magic): summary start, summary offset start, CRC -> none
    path.write_bytes(bytes(data))
    with open(path, "rb") as fh:
        assert make_reader(fh).get_summary() is None
    back = read_mcap_channels(path)
    np.testing.assert_array_equal(back["t_s"], ns / 1e9)
    np.testing.assert_array_equal(back["v"], np.linspace(0, 1, n))
    assert read_mcap_json(path, "/x/notes") == [(0.0, {"t": 0.0})]


def test_controller_and_unknown_channels_are_recorded(default_run, tmp_path):
    """Every ctrl_* channel (and any channel twin.files.record does not know yet) reaches both files."""
    import dataclasses

    _, loaded, result, _ = default_run
    n = len(result.channels["t_s"])
    extra = {"ctrl_reference_m": np.linspace(0, 1, n), "ctrl_f_adj_n": np.full(n, np.nan), "future_channel_x": np.arange(n, dtype=float)}
    result = dataclasses.replace(result, channels={**result.channels, **extra})
    write_recordings(tmp_path, loaded, result)
    assert_files_valid(tmp_path)
    back = read_mcap_channels(tmp_path / MCAP_NAME)
    rrd = read_rrd_channels(tmp_path / RRD_NAME)
    for name, values in extra.items():
        np.testing.assert_array_equal(back[name], values)
        np.testing.assert_allclose(rrd[name], values, rtol=1e-15)  # a channel shown in mm reads back through the scale
    from mcap.reader import make_reader

    with open(tmp_path / MCAP_NAME, "rb") as fh:
        topics = {ch.topic for ch in make_reader(fh).get_summary().channels.values()}
    assert {"/rig/controller", "/rig/other"} <= topics


def test_spawn_opens_the_finished_file_and_a_failing_viewer_cannot_touch_it(tmp_path, monkeypatch):
    """--spawn with a display set but no viewer that can reach it: the files are complete before the viewer starts."""
    import twin.files.record
    from twin import cli

    opened = []
    monkeypatch.setenv("DISPLAY", ":99")  # no X server behind it

    def viewer(recording):
        assert_files_valid(recording.parent)  # complete and closed before any viewer starts
        opened.append(recording)

    monkeypatch.setattr(twin.files.record, "open_in_viewer", viewer)
    args = ["run", str(DEFAULT), "--set", "duration='1 s'", "--set", "settle_time='0 s'", "--out", str(tmp_path / "a"), "--spawn"]
    cli.main(args)
    assert_files_valid(tmp_path / "a")
    assert opened == [tmp_path / "a" / RRD_NAME]
    assert not list((tmp_path / "a").glob("*.part"))


def test_the_mcap_topics_are_the_ones_docs_outputs_names_and_other_only_for_unknown_channels(default_run):
    """Issue 28 item 9: docs/outputs.md listed ``/rig/other`` as if every log had it; a default run's has not (every
    channel of the rig is on a subsystem's topic); the unknown ones reach it (the test above)."""
    from mcap.reader import make_reader

    from twin.files.record.streams import group_of
    from twin.rig.channels import CHANNEL_NAMES

    folder, _, result, _ = default_run
    with open(folder / MCAP_NAME, "rb") as fh:
        topics = {ch.topic for ch in make_reader(fh).get_summary().channels.values()}
    bulk = {"/rig/motion", "/rig/pneumatics", "/rig/sensors", "/rig/controller"}  # the hybrid law exposes signals
    assert topics == bulk | {"/rig/tf", "/rig/scene", "/rig/events"}
    assert [name for name in (*CHANNEL_NAMES, *result.channels) if name != "t_s" and group_of(name) == "other"] == []
    page = (Path(__file__).resolve().parent.parent / "docs" / "outputs.md").read_text()
    assert "`/rig/other` appears only when a run\nhas channels none of those carries" in page
