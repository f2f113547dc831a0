"""The shipped RAPID module, the driver and the emulator name the same variables and the same
module, and the module moves with ``MoveAbsJ … fine`` (the module itself runs only on a controller)."""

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


def test_the_emulator_serves_the_modules_variables_with_their_types() -> None:
    pers = _pers()
    assert {k: pers[k] for k in VARIABLES} == VARIABLES
    assert pers["gc_speed"] == "speeddata"


def test_the_driver_uses_only_the_modules_variables() -> None:
    source = Path(rws.__file__).read_text(encoding="utf-8")
    used = set(re.findall(r'"(gc_\w+)"', source))
    assert used == {"gc_target", "gc_request", "gc_done", "gc_error"}
    assert used <= set(_pers())
