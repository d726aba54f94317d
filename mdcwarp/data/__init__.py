"""Marker data: container, synthetic tai chi ground truth, goal trajectories (splines)."""

from .markerdata import MarkerData
from .readers import MarkerFileError, read_c3d, read_markers, read_trc
from .synthetic import tai_chi, tai_chi_q
from .trajectory import spline_goals

__all__ = ["MarkerData", "tai_chi", "tai_chi_q", "spline_goals", "read_c3d", "read_trc", "read_markers", "MarkerFileError"]
