"""An external controller of a described rig's many actuators (issue 26 item 3): wire format 2's hello names the
transducers and actuators, then fixed-size frames; lock-step it is bit for bit the same law in the twin's process."""

from __future__ import annotations

import socket
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import twin
from tests.test_rig_description import _cli
from twin.client import serve
from twin.wire import HELLO, MAGIC_2, hello_2, read_hello_2, reply_2, request_2

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "controllers" / "beam_skyhook.toml"
SHORT = ["duration='3 s'", "settle_time='1 s'"]
sys.path.insert(0, str(ROOT / "examples" / "controllers"))
from beam_skyhook import BeamSkyhook  # noqa: E402


def _free_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


def test_the_hello_and_the_frames_have_the_sizes_the_docs_give():
    message = hello_2(0.001, ("xs_front", "xd_front"), ("front_valve",))
    assert message[:4] == b"TWN2" and int.from_bytes(message[4:8], "little") == HELLO
    assert read_hello_2(message) == (0.001, ("xs_front", "xd_front"), ("front_valve",))
    assert request_2(4).size == 24 + 16 * 4 and reply_2(3).size == 16 + 8 * 3
    assert MAGIC_2.to_bytes(4, "little") == b"TWN2"


def test_an_external_rig_controller_lock_step_is_the_same_law_in_process_bit_for_bit():
    address = _free_address()
    law = BeamSkyhook(1000.0, v_on=6.5, link_voltage=9.0)
    served: list[int] = []
    peer = threading.Thread(target=lambda: served.append(serve(law, address)), daemon=True)
    peer.start()
    external = twin.run_scenario(EXAMPLE, overrides=[*SHORT, f"controller={{type='external', address='{address}', timeout='30 s'}}"])
    peer.join(30)
    in_process = twin.run_scenario(EXAMPLE, overrides=SHORT)
    assert external.status == in_process.status == "completed", external.result.events
    assert served == [len(in_process.channels["t_s"])]
    a, b = external.channels, in_process.channels
    different = [k for k in b if not k.startswith("ctrl_") and not np.array_equal(a[k], b[k])]
    assert different == []


def test_a_function_answers_by_name_and_unnamed_actuators_get_what_it_says(tmp_path):
    address = _free_address()
    seen: list[dict] = []

    def law(t, readings):
        seen.append(readings)
        return {"front_valve": 6.0, "rear_valve": 0.0, "link_valve": 9.0}

    peer = threading.Thread(target=lambda: serve(law, address), daemon=True)
    peer.start()
    run = twin.run_scenario(EXAMPLE, overrides=[*SHORT, f"controller={{type='external', address='{address}', timeout='30 s'}}"])
    peer.join(30)
    assert run.status == "completed"
    assert set(seen[0]) == {"xs_front", "xs_rear", "xd_front", "xd_rear", "p_front", "p_rear"}  # every transducer of the beam
    ch = run.channels
    assert set(np.unique(ch["valve_voltage_front_valve_v"])) == {6.0} and set(np.unique(ch["valve_voltage_link_valve_v"])) == {9.0}


def test_a_peer_that_speaks_wire_format_1_to_a_network_rig_ends_the_run_with_one_line(tmp_path):
    address = _free_address()
    peer = threading.Thread(target=lambda: serve(lambda t, xs, xd, ps: 6.0, address), daemon=True)
    peer.start()
    code, _, err = _cli(
        "run", str(EXAMPLE), "--out", str(tmp_path / "run"), *(a for s in SHORT for a in ("--set", s)),
        "--set", f"controller={{type='external', address='{address}', timeout='5 s'}}",
    )  # fmt: skip
    assert code == 1, err
    import json

    events = json.loads((tmp_path / "run" / "metrics.json").read_text())["events"]
    assert any(e["name"] == "controller_error" for e in events), events


@pytest.mark.parametrize(
    "controller, message",
    [
        ("{type='external', inputs=['xs_middle']}", "ExternalRigController.inputs names 'xs_middle', which is no transducer"),
        ("{type='external', commands=['damper']}", "ExternalRigController.commands names 'damper', which is no actuator"),
        ("{type='external', realtime=true}", "controller.realtime: an external controller of a network rig runs lock-step"),
    ],
)
def test_an_external_controller_that_does_not_fit_the_rig_is_one_line(tmp_path, controller, message):
    code, _, err = _cli("check", str(EXAMPLE), "--set", f"controller={controller}")
    assert code == 2 and err.count("\n") == 1 and message in err, err
