"""``twin replay --record`` (issue 14): replay.rrd and replay.mcap hold the twin's and the measured series side by side,
valid (``rerun rrd verify``, ``rerun mcap check``), and read back equal to their sources sample for sample."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.test_record import mcap_check, rrd_verify
from twin.cli import main
from twin.files.record.readback import read_mcap_channels, read_mcap_metadata, read_rrd_channels, read_rrd_entities
from twin.measured import load_map
from twin.measured.channel_map import QUANTITIES
from twin.measured.overlay import MCAP_NAME, MEASURED_PREFIX, RRD_NAME, SERIES
from twin.measured.replay import replay

RECORDS = Path(__file__).resolve().parent.parent / "examples" / "records"
COMPARED = [s[0] for s in SERIES]


@pytest.fixture(scope="module")
def short_map(tmp_path_factory) -> Path:
    """The shipped synthetic map with a 1.5 s window (a short replay of the shipped sweep)."""
    path = tmp_path_factory.mktemp("map") / "short.map.toml"
    path.write_text('window = ["1 s", "2.5 s"]\n' + (RECORDS / "synthetic.map.toml").read_text())
    return path


@pytest.fixture(scope="module")
def replayed(short_map, tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "run"
    return replay(RECORDS / "synthetic_sweep.csv", load_map(short_map), out=out, record=True)


def test_the_overlay_files_are_valid(replayed):
    folder = replayed.folder
    assert {RRD_NAME, MCAP_NAME, "recording.rrd", "log.mcap"} <= {p.name for p in folder.iterdir()}
    assert not list(folder.glob("*.part"))
    assert "1 file verified without error" in rrd_verify(folder / RRD_NAME)
    text = mcap_check(folder / MCAP_NAME)
    assert "/twin/compared" in text and "/measured/compared" in text


def test_the_rrd_holds_both_series_exactly(replayed):
    twin, measured = replayed.run.channels, replayed.measured
    n = measured.t_s.size
    assert n == 1501 and twin["t_s"].size == n
    entities = read_rrd_entities(replayed.folder / RRD_NAME)
    for channel, _, _, scale, _ in SERIES:
        q = next(k for k, v in QUANTITIES.items() if v[0] == channel)
        for side, source in (("twin", twin[channel]), ("measured", measured.channels[channel])):
            comps = entities[f"/{side}/{q}"]
            np.testing.assert_array_equal(comps["sim_time"], np.round(twin["t_s"] * 1e9) / 1e9)
            np.testing.assert_array_equal(comps["Scalars:scalars"][:, 0], source * scale)  # display units, exactly
            assert comps["static"]["SeriesLines:names"][0].endswith(side)
        twin_style, measured_style = entities[f"/twin/{q}"]["static"], entities[f"/measured/{q}"]["static"]
        assert twin_style["SeriesLines:colors"] != measured_style["SeriesLines:colors"]
        assert measured_style["SeriesLines:widths"][0] < twin_style["SeriesLines:widths"][0]
    back = read_rrd_channels(replayed.folder / RRD_NAME)  # both sets in SI, the measured ones as measured_<channel>
    assert set(back) == {"t_s", *COMPARED, *(MEASURED_PREFIX + c for c in COMPARED)}
    np.testing.assert_allclose(back[MEASURED_PREFIX + "ps_pa"], measured.channels["ps_pa"], rtol=1e-15)
    scores = entities["/replay/scores"]["static"]["TextDocument:text"][0]
    xs = replayed.scores["xs_m"]
    assert (
        f"| Xs carrier | {100 * xs['nrmse']:.2f} % | {xs['rms_error'] * 1e3:.4g} mm | {xs['bias'] * 1e3:+.3g} mm |" in scores
        and "synthetic" in scores
    )


def test_the_mcap_holds_both_series_exactly(replayed):
    twin, measured = replayed.run.channels, replayed.measured
    back = read_mcap_channels(replayed.folder / MCAP_NAME)  # one time base: both topics on the same samples
    assert set(back) == {"t_s", *COMPARED, *(MEASURED_PREFIX + c for c in COMPARED)}
    np.testing.assert_array_equal(back["t_s"], np.round(twin["t_s"] * 1e9) / 1e9)
    for channel in COMPARED:
        np.testing.assert_array_equal(back[channel], twin[channel])
        np.testing.assert_array_equal(back[MEASURED_PREFIX + channel], measured.channels[channel])
    document = json.loads(read_mcap_metadata(replayed.folder / MCAP_NAME, "twin_replay")["replay_json"])
    assert document == json.loads((replayed.folder / "replay.json").read_text())


def test_cli_replay_record_names_the_overlay(short_map, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["replay", str(RECORDS / "synthetic_step.csv"), "--map", str(short_map), "--out", str(out), "--record", "--progress", "off"]
    assert main(args) == 0
    assert f"rerun {out / RRD_NAME}" in capsys.readouterr().out
    assert (out / RRD_NAME).is_file() and (out / MCAP_NAME).is_file()
