"""Robot models shipped as data files (``*.json`` beside this module, the robot-file layout).

The registry is the set of those files, each known by its ``name`` field: adding a robot is adding
a file. Reading these package resources is the only file access in libcal; anything else comes in
as objects from the caller.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any, Final

from libcal.kinematics import RobotModel

#: The seed paper's robot (``irb6650s.json``): the default robot of every command and service.
SEED_ROBOT: Final = "abb-irb6650s"


@cache
def _documents() -> dict[str, dict[str, Any]]:
    """Each shipped robot file's content by its ``name`` (read once)."""
    docs: dict[str, dict[str, Any]] = {}
    for entry in sorted(resources.files(__name__).iterdir(), key=lambda e: e.name):
        if not entry.name.endswith(".json"):
            continue
        data = json.loads(entry.read_text(encoding="utf-8"))
        name = str(data["name"])
        if name in docs:
            raise ValueError(f"libcal/robots/{entry.name}: robot name {name!r} is used by two files")
        docs[name] = data
    return docs


def available_robots() -> list[str]:
    """Names of the built-in robot models."""
    return sorted(_documents())


def load_robot(name: str) -> RobotModel:
    """The built-in robot model ``name`` (see :func:`available_robots`)."""
    docs = _documents()
    if name not in docs:
        raise ValueError(f"robot: unknown built-in model {name!r}; choose one of {available_robots()}")
    return RobotModel.from_dict(docs[name])
