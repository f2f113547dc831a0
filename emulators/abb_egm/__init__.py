"""An emulated ABB controller's EGM position stream (``EgmRobot`` over UDP), for tests and the demo.

Not part of grindcell: nothing under ``services/`` imports it (tests/test_layering.py). It speaks
the wire format of ``services/robot_adapter/egm/egm.proto`` and drives the stream from a simulated
robot motion, with a configurable latency, clock offset, packet loss and late packets.
"""
