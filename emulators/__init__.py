"""Protocol emulators of the cell's real devices, for the tests and the demo: separate processes on
loopback that the drivers talk to over the wire. Nothing in ``services`` imports them."""
