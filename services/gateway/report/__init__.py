"""The calibration report: one self-contained HTML page (inline SVG plots) per calibration."""

from services.gateway.report._render import render_report

__all__ = ["render_report"]
