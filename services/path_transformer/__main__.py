"""The path transformer: blade registration and grinding-path transformation with a calibration."""

from services.path_transformer.main import main

if __name__ == "__main__":  # not when a worker process (anyio, multiprocessing) re-imports the main module
    main()
