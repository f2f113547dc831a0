"""An emulated ABB controller speaking Robot Web Services 1.0 (RobotWare 6: HTTP, digest auth)
or 2.0 (RobotWare 7: HTTPS with a self-signed certificate, basic auth), running grindcell's RAPID
server module ``GcServer`` on the simulated robot. ``python -m emulators.abb_rws --help``."""
