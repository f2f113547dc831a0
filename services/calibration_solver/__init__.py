"""The calibration solver: runs a job across the robot and scanner adapters, then solves."""
