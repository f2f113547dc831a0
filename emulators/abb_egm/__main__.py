"""``python -m emulators.abb_egm``: the emulated controller's EGM stream."""

from emulators.abb_egm.sender import main

main()
