"""Batched articulated dynamics in Warp: kinematics, marker Jacobians, CRBA, RNEA, LTDL, integration."""

from .batch import TRIAL_PAD, Dynamics, alloc, upload_models
from .kernels import get as get_kernels

__all__ = ["Dynamics", "alloc", "upload_models", "get_kernels", "TRIAL_PAD"]
