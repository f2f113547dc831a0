"""Developer tools run with ``python -m services.tools.<name>``."""
