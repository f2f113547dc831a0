"""libcal — the pure numerical library of grindcell.

Frames: ``T_a_b`` (4×4) maps frame b into frame a. Units: mm and rad. Arrays are batch-first.
libcal does no I/O (beyond reading its own packaged robot files), no logging set-up and imports
nothing from the bus, web or schema layers.
"""

from libcal._types import FloatArray, Joints, Points3, SE3Batch
from libcal.cell import CellModel, prediction_errors
from libcal.kinematics import RobotModel, forward_kinematics
from libcal.parameters import ParameterSet
from libcal.robots import available_robots, load_robot
from libcal.volume import MeasurementVolume

__version__ = "0.1.0"

__all__ = [
    "CellModel",
    "FloatArray",
    "Joints",
    "MeasurementVolume",
    "ParameterSet",
    "Points3",
    "RobotModel",
    "SE3Batch",
    "__version__",
    "available_robots",
    "forward_kinematics",
    "load_robot",
    "prediction_errors",
]
