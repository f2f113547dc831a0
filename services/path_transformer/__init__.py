"""The path transformer: blade registration and grinding-path transformation with a calibration."""
