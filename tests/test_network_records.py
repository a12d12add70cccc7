"""Measured records on a described network rig (issue 25 item 7): channel maps by element, replay with every post on
its own measured motion and every valve on its measured voltage, and a fit of an element's parameter."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import twin
from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
BEAM = ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml"
RECORDED = {  # record column -> (unit, map quantity)
    "xd_front_m": ("m", "xd_front"),
    "xd_rear_m": ("m", "xd_rear"),
    "xs_front_m": ("m", "xs_front"),
    "xs_rear_m": ("m", "xs_rear"),
    "p_front_pa": ("Pa", "p_front"),
    "pitch_rad": ("rad", "pitch"),
    "valve_voltage_front_valve_v": ("V", "valve_voltage_front_valve"),
    "valve_voltage_rear_valve_v": ("V", "valve_voltage_rear_valve"),
    "valve_voltage_link_valve_v": ("V", "valve_voltage_link_valve"),
}


def _record(folder: Path, *sets: str, leave_out: tuple[str, ...] = ()) -> tuple[Path, Path]:
    """A CSV record of the beam's own run (5 s, every valve at 6 V; ``sets`` change the rig) and its channel map."""
    run = twin.run_scenario(BEAM, overrides=["duration='5 s'", "settle_time='1 s'", *sets])
    names = list(RECORDED)
    lines = ["time [s]," + ",".join(f"{n} [{RECORDED[n][0]}]" for n in names)]
    lines += [",".join(repr(float(v)) for v in row) for row in np.column_stack([run.channels["t_s"]] + [run.channels[n] for n in names])]
    record = folder / "beam.csv"
    record.write_text("\n".join(lines) + "\n")
    tables = []
    for name, (_, quantity) in RECORDED.items():
        if quantity not in leave_out:
            tables.append(f'[channels.{quantity}]\nchannel = "{name}"\n' + ('pressure = "absolute"\n' if quantity.startswith("p_") else ""))
    channel_map = folder / "beam.map.toml"
    channel_map.write_text("\n".join(tables))
    return record, channel_map


def test_a_replay_of_the_beams_own_run_drives_each_post_and_valve_and_scores_every_channel(tmp_path):
    record, channel_map = _record(tmp_path)
    out = tmp_path / "replay"
    code, stdout, err = _cli("replay", str(record), "--map", str(channel_map), "--scenario", str(BEAM), "--out", str(out))
    assert code == 0, err
    document = json.loads((out / "replay.json").read_text())
    for name in ("xs_front_m", "xs_rear_m", "p_front_pa", "pitch_rad"):  # the same model, driven by its own motion: within 0.5 %
        assert document["metrics"][name]["nrmse"] < 0.005, (name, document["metrics"][name])
        assert document["metrics"][name]["correlation"] > 0.9999
    assert set(document["frf"]) == {"front", "rear"} and document["frf"]["rear"]["magnitude_rms_db"] < 0.1
    assert (out / "replay_xd_front.csv").exists() and (out / "replay_xd_rear.csv").exists() and (out / "replay.png").stat().st_size > 20_000
    assert "xs_front_m" in stdout and " m " in stdout and "-" in stdout.split("valve_voltage_link_valve_v")[1].split("\n")[0]  # units; constant: "-"


@pytest.mark.parametrize(
    "change, message",
    [
        ({"leave_out": ("xd_rear",)}, "channels.xd_rear: a replay needs every post's motion"),
        ({"leave_out": ("valve_voltage_link_valve",)}, "channels.valve_voltage_link_valve: an open-loop replay needs every valve's voltage"),
        ({"rename": ("xs_front", "xs_frnt")}, "channels.xs_frnt: unknown twin quantity (did you mean 'xs_front'?)"),
    ],
    ids=["a post without motion", "a valve without voltage", "a misspelt element"],
)
def test_a_network_rigs_map_that_cannot_drive_the_replay_is_one_line(tmp_path, change, message):
    record, channel_map = _record(tmp_path, leave_out=change.get("leave_out", ()))
    if "rename" in change:
        old, new = change["rename"]
        channel_map.write_text(channel_map.read_text().replace(f"[channels.{old}]", f"[channels.{new}]"))
    code, _, err = _cli("replay", str(record), "--map", str(channel_map), "--scenario", str(BEAM), "--out", str(tmp_path / "replay"))
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_a_closed_loop_replay_needs_no_valve_voltage(tmp_path):
    record, channel_map = _record(tmp_path, leave_out=("valve_voltage_front_valve", "valve_voltage_rear_valve", "valve_voltage_link_valve"))
    code, _, err = _cli("replay", str(record), "--map", str(channel_map), "--scenario", str(BEAM), "--controller", "--out", str(tmp_path / "r"))
    assert code == 0, err
    assert json.loads((tmp_path / "r" / "replay.json").read_text())["metrics"]["xs_front_m"]["nrmse"] < 0.005


def test_twin_fit_recovers_a_springs_volume_on_the_beam(tmp_path):
    """The record made with the front spring's volume at 1.0 L (the description's: 1.22 L); the fit starts at 1.22 L."""
    record, channel_map = _record(tmp_path, "rig.springs.front.volume0='1.0 L'")
    out = tmp_path / "fit"
    code, stdout, err = _cli(
        "fit", str(record), "--map", str(channel_map), "--scenario", str(BEAM), "--params", "rig.springs.front.volume0=0.6 L:2 L",
        "--out", str(out), "--workers", "1",
    )  # fmt: skip
    assert code == 0, err
    report = json.loads((out / "fit.json").read_text())
    volume = report["parameters"]["rig.springs.front.volume0"]
    assert volume["value"] == pytest.approx(1.0e-3, rel=0.01)
    assert volume["given_unit"] == "L" and volume["value_in_given_unit"] == pytest.approx(1e3 * volume["value"])  # the bounds' unit
    assert "L)" in stdout
    assert "--set rig.springs.front.volume0=" in stdout
    assert 'set = ["rig.springs.front.volume0=' in (out / "parameters.toml").read_text()
