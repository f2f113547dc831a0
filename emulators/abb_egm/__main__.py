"""``python -m emulators.abb_egm``: the emulated controller's EGM stream."""

from emulators.abb_egm.sender import main

if __name__ == "__main__":  # not when a worker process (anyio, multiprocessing) re-imports the main module
    main()
