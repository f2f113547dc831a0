"""The robot adapter: joint readings, the controller's nominal flange pose, joint-target moves."""
