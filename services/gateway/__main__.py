"""The MES gateway process."""

from services.gateway.main import main

if __name__ == "__main__":  # not when a worker process (anyio, multiprocessing) re-imports the main module
    main()
