"""The path transformer: blade registration and grinding-path transformation with a calibration."""

from services.path_transformer.main import main

main()
