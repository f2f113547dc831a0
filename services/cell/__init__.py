"""Running a cell locally: the process launcher, and clients for status and calibration jobs."""
