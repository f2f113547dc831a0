"""The committed ``egm_pb2`` is what ``egm.proto`` generates, and the wire format keeps ABB's
field numbers; the driver never imports the emulators."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import services
from libcal.frames import make_transform, rot_z
from services.robot_adapter.egm import EgmStreamError, decode, egm_pb2, encode

EGM = Path(services.__file__).parent / "robot_adapter" / "egm"


def test_generated_module_matches_the_proto(tmp_path: Path) -> None:
    pytest.importorskip("grpc_tools")  # a dev dependency: regenerating needs protoc
    subprocess.run(
        [
            sys.executable,
            "-m",
            "grpc_tools.protoc",
            f"-I{EGM}",
            f"--python_out={tmp_path}",
            f"--pyi_out={tmp_path}",
            str(EGM / "egm.proto"),
        ],
        check=True,
    )
    for name in ("egm_pb2.py", "egm_pb2.pyi"):
        assert (tmp_path / name).read_text() == (EGM / name).read_text(), f"regenerate {name}"


def _varint_key(field: int, wire_type: int) -> int:
    return (field << 3) | wire_type


def test_wire_format_has_abbs_field_numbers() -> None:
    # Hand-built bytes (not through protobuf): EgmRobot.header (1) { seqno (1) = 7 }.
    data = bytes([_varint_key(1, 2), 2, _varint_key(1, 0), 7])
    msg = egm_pb2.EgmRobot.FromString(data)
    assert msg.header.seqno == 7
    # feedBack (2) { time (4) { sec (1) = 3, usec (2) = 5 } }
    clock = bytes([_varint_key(1, 0), 3, _varint_key(2, 0), 5])
    fb = bytes([_varint_key(4, 2), len(clock), *clock])
    msg = egm_pb2.EgmRobot.FromString(bytes([_varint_key(2, 2), len(fb), *fb]))
    assert (msg.feedBack.time.sec, msg.feedBack.time.usec) == (3, 5)


def test_units_at_the_door_round_trip() -> None:
    T = make_transform(rot_z(np.deg2rad(30.0)), np.array([1200.0, -50.0, 900.0]))
    q = np.deg2rad([10.0, -20.0, 30.0, 0.0, 45.0, 90.0])
    msg = egm_pb2.EgmRobot.FromString(encode(3, 12.5, q, T))
    assert list(msg.feedBack.joints.joints) == pytest.approx([10.0, -20.0, 30.0, 0.0, 45.0, 90.0])
    o = msg.feedBack.cartesian.orient  # ABB: w first; cos(15°), 0, 0, sin(15°)
    assert [o.u0, o.u1, o.u2, o.u3] == pytest.approx([np.cos(np.pi / 12), 0, 0, np.sin(np.pi / 12)])
    s = decode(msg.SerializeToString())
    assert s.stamp == pytest.approx(12.5) and np.allclose(s.q, q) and np.allclose(s.T_B_E, T)


def test_a_message_without_feedback_is_refused_naming_the_field() -> None:
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = 4
    with pytest.raises(EgmStreamError, match=r"message 4: feedBack\.joints is missing"):
        decode(msg.SerializeToString())


def test_services_never_import_the_emulators() -> None:
    root = Path(services.__file__).parent
    offences = []
    for src in root.rglob("*.py"):
        for node in ast.walk(ast.parse(src.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offences += [f"{src}: {n}" for n in names if n.split(".")[0] == "emulators"]
    assert offences == []
