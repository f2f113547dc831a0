"""``python -m services.cli``: the ``grindcell`` command."""

from services.cli.entry import main

if __name__ == "__main__":  # not when a worker process (anyio, multiprocessing) re-imports the main module
    main()
