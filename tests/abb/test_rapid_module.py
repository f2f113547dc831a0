"""The shipped RAPID module, the driver and the emulator name the same variables and the same
module, the module moves with ``MoveAbsJ … fine`` and sweeps with three timed ``MoveAbsJ`` (the
module itself runs only on a controller; its sweep has never run on one)."""

from __future__ import annotations

import re
from pathlib import Path

import services.robot_adapter
from emulators.abb_rws.controller import VARIABLES
from services.robot_adapter.abb import rws

MODULE = Path(services.robot_adapter.__file__).parent / "rapid" / "GcServer.mod"


def _pers() -> dict[str, str]:
    text = MODULE.read_text(encoding="utf-8")
    return {name: kind for kind, name in re.findall(r"^\s*PERS\s+(\w+)\s+(\w+)\s*:=", text, re.MULTILINE)}


def test_module_header_and_name() -> None:
    text = MODULE.read_text(encoding="utf-8")
    assert re.match(rf"MODULE {rws.MODULE}\b", text) and text.rstrip().endswith("ENDMODULE")
    assert re.search(r"MoveAbsJ gc_target, gc_speed, fine, tool0;", text)
    assert "ErrWrite" in text and "ReadCfgData" in text


def test_the_sweep_is_out_forward_back_in_quarter_half_quarter_of_its_time() -> None:
    text = MODULE.read_text(encoding="utf-8")
    moves = re.findall(r"MoveAbsJ (\w+), gc_speed \\T:=gc_sweep_s / (\d), fine, tool0;", text)
    assert moves == [("plus", "4"), ("minus", "2"), ("ref", "4")]
    assert re.search(
        r"ref := CJointT\(\);\s+plus := gc_offset\(ref, 1\);\s+minus := gc_offset\(ref, -1\);", text
    )
    assert re.search(r"IF gc_kind = 1 THEN\s+gc_sweep;\s+ELSE\s+gc_move;", text)
    # every robot axis of the amplitude is applied, once each
    axes = re.findall(
        r"out\.robax\.rax_(\d) := ref\.robax\.rax_\1 \+ sign \* gc_sweep_dq\.robax\.rax_\1;", text
    )
    assert axes == [str(i) for i in range(1, 7)]


def test_the_emulator_serves_the_modules_variables_with_their_types() -> None:
    pers = _pers()
    assert {k: pers[k] for k in VARIABLES} == VARIABLES
    assert pers["gc_speed"] == "speeddata"


def test_the_driver_uses_only_the_modules_variables() -> None:
    source = Path(rws.__file__).read_text(encoding="utf-8")
    used = set(re.findall(r'"(gc_\w+)"', source))
    assert used == {"gc_target", "gc_request", "gc_done", "gc_error", "gc_kind", "gc_sweep_dq", "gc_sweep_s"}
    assert used <= set(_pers())
