"""An emulated vendor scanner software that exports one cloud file per trigger (the other side of
``services/scanner_adapter/export_folder.py``'s handshake), for tests and the demo."""
