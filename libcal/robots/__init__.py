"""Robot models shipped as data files (``*.json`` beside this module, the robot-file layout).

Reading these package resources is the only file access in libcal; anything else comes in as
objects from the caller.
"""

from __future__ import annotations

import json
from importlib import resources

from libcal.kinematics import RobotModel

_FILES = {"abb-irb6650s": "irb6650s.json", "ur10": "ur10.json"}


def available_robots() -> list[str]:
    """Names of the built-in robot models."""
    return sorted(_FILES)


def load_robot(name: str) -> RobotModel:
    """The built-in robot model ``name`` (see :func:`available_robots`)."""
    if name not in _FILES:
        raise ValueError(f"robot: unknown built-in model {name!r}; choose one of {available_robots()}")
    text = resources.files(__name__).joinpath(_FILES[name]).read_text(encoding="utf-8")
    return RobotModel.from_dict(json.loads(text))
