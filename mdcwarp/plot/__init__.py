"""Figures: the paper's per-trial figures (Fig. 2-4)."""

from .figures import paper_figures, plot_errors, plot_joint_angles, plot_markers, save

__all__ = ["paper_figures", "plot_errors", "plot_joint_angles", "plot_markers", "save"]
