"""The calibration report: one self-contained HTML page (inline SVG plots) per calibration, printable
on A4 and printed to PDF by headless Chromium."""

from services.report._pdf import find_chromium, print_pdf
from services.report._render import SECTIONS, render_report

__all__ = ["SECTIONS", "find_chromium", "print_pdf", "render_report"]
