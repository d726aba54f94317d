"""Baselines direct marker control is compared with: per-frame inverse kinematics."""

from .ik import IKSettings, InverseKinematics

__all__ = ["IKSettings", "InverseKinematics"]
