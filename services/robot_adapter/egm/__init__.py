"""ABB Externally Guided Motion (EGM): the controller's joint and pose feedback stream over UDP.

``egm.proto`` is ABB's message definition (field numbers from RobotWare's template);
``egm_pb2`` is generated from it and committed, pinned to the protobuf runtime in pyproject.
:mod:`.receiver` listens for the controller's ``EgmRobot`` messages and keeps the stream,
converted at the door to rad, mm and 4×4 poses.
"""

from services.robot_adapter.egm.receiver import EgmReceiver, EgmSample, EgmStreamError, decode, encode

__all__ = ["EgmReceiver", "EgmSample", "EgmStreamError", "decode", "encode"]
