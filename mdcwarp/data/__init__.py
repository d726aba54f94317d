"""Marker data: container, C3D/TRC readers, goal trajectories (splines). No dynamics."""

from .markerdata import MarkerData, warn_unseen
from .readers import MarkerFileError, read_c3d, read_markers, read_trc
from .trajectory import spline_goals

__all__ = ["MarkerData", "spline_goals", "read_c3d", "read_trc", "read_markers", "MarkerFileError", "warn_unseen"]
