"""Human model: skeleton tree, de Leva anthropometric scaling, marker sets, MJCF export."""

from .human import PAPER_MARKERS, SEGMENT_GROUPS, MarkerSet, Model, build_human, load_markerset
from .mjcf import to_mjcf
from .scaling import ScalingReport, estimate_scaling, register_markers, scale_and_register, scaled_copy

__all__ = ["Model", "MarkerSet", "build_human", "load_markerset", "to_mjcf", "SEGMENT_GROUPS", "PAPER_MARKERS",
           "ScalingReport", "estimate_scaling", "register_markers", "scale_and_register", "scaled_copy"]
