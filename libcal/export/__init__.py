"""Exports of a calibration: the DH table, a URDF, and corrected robot targets."""

from libcal.export._dh_table import dh_delta_max, dh_table_csv
from libcal.export._targets import CorrectedTargets, correct_targets
from libcal.export._urdf import cell_urdf

__all__ = ["CorrectedTargets", "cell_urdf", "correct_targets", "dh_delta_max", "dh_table_csv"]
