"""Per-trial figures of a reconstruction (the paper's Fig. 2-4), matplotlib with the Agg backend."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_joint_angles", "plot_markers", "plot_errors", "save", "paper_figures"]

ARM_DOFS = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "pronation",
            "wrist_flexion", "wrist_deviation")


def save(fig, path_stem: str, formats=("png", "pdf")) -> list[str]:
    """Save ``fig`` as ``path_stem.png`` and ``.pdf``; returns the paths."""
    out = []
    for ext in formats:
        p = f"{path_stem}.{ext}"
        fig.savefig(p, dpi=150, bbox_inches="tight")
        out.append(p)
    plt.close(fig)
    return out


def _shade_flagged(axes, result, trial) -> bool:
    """Shade the frames the controller did not track (``Result.frame_flag``: re-seated, settling
    after it, or diverged) on every axis of ``axes``; returns whether there were any."""
    flags = getattr(result, "frame_flag", None)
    if flags is None or not np.any(flags[trial]):
        return False
    t = result.time
    dt = t[1] - t[0] if len(t) > 1 else 0.0
    bad = np.concatenate([[0], (np.asarray(flags[trial]) != 0).astype(np.int8), [0]])
    starts, stops = np.flatnonzero(np.diff(bad) == 1), np.flatnonzero(np.diff(bad) == -1)
    for ax in np.ravel(axes):
        for a, b in zip(starts, stops):
            ax.axvspan(t[a] - dt / 2, t[b - 1] + dt / 2, color="tab:red", alpha=0.15, lw=0)
    return True


def _flag_note(flagged: bool) -> str:
    return "\nshaded: frames not tracked (re-seated after a divergence, or diverged)" if flagged else ""


def _title(result, trial):
    tr = result.trials[trial]
    lv = " > ".join("{" + ", ".join(level) + "}" for level in tr.tasks.levels)
    return f"trial {trial}: {lv}"


def plot_joint_angles(result, trial: int = 0):
    """Fig. 2: shoulder, elbow and wrist angles [deg] over time (reconstructed; truth dashed)."""
    fig, axes = plt.subplots(len(ARM_DOFS), 2, figsize=(9, 11), sharex=True)
    t = result.time
    for col, side in enumerate(("r", "l")):
        for row, base in enumerate(ARM_DOFS):
            ax = axes[row, col]
            name = f"{base}_{side}"
            i = result.coord_names.index(name)
            ax.plot(t, np.rad2deg(result.angles[trial, :, i]), lw=1.4, label="reconstructed")
            if result.angles_true is not None:
                ax.plot(t, np.rad2deg(result.angles_true[trial, :, i]), "k--", lw=0.9, label="ground truth")
            ax.set_ylabel(f"{base.replace('_', ' ')}\n[deg]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title("right arm" if side == "r" else "left arm", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7, loc="best")
    flagged = _shade_flagged(axes, result, trial)
    fig.suptitle("Joint angles (" + _title(result, trial) + ")" + _flag_note(flagged), fontsize=10)
    fig.tight_layout()
    return fig


def _controlled(result, trial):
    lev = result.controlled[trial]
    idx = [int(i) for i in np.flatnonzero(lev > 0)]
    return sorted(idx, key=lambda i: (lev[i], i))


def plot_markers(result, trial: int = 0):
    """Fig. 3: tracked vs goal trajectory (x, y, z [m]) of every controlled marker."""
    idx = _controlled(result, trial)
    fig, axes = plt.subplots(len(idx), 3, figsize=(10, 2.0 * len(idx) + 1), sharex=True, squeeze=False)
    t = result.time
    for r, m in enumerate(idx):
        for c, axn in enumerate("xyz"):
            ax = axes[r, c]
            ax.plot(t, result.marker_goal[trial, :, m, c], "k--", lw=1.0, label="goal")
            ax.plot(t, result.marker_tracked[trial, :, m, c], lw=1.3, alpha=0.85, label="tracked")
            ax.set_ylabel(f"{result.marker_names[m]} {axn} [m]\n(level {result.controlled[trial, m]})", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7)
    flagged = _shade_flagged(axes, result, trial)
    fig.suptitle("Controlled markers: tracked vs goal (" + _title(result, trial) + ")" + _flag_note(flagged), fontsize=10)
    fig.tight_layout()
    return fig


def plot_errors(result, trial: int = 0):
    """Fig. 4: marker-error margins [mm] and joint-error margins [deg] over time."""
    idx = _controlled(result, trial)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    t = result.time
    for m in idx:
        a1.plot(t, 1e3 * result.marker_error[trial, :, m], lw=1.1,
                label=f"{result.marker_names[m]} (level {result.controlled[trial, m]})")
    a1.set_ylabel("marker error [mm]")
    a1.set_yscale("log")
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8)
    a2.plot(t, np.rad2deg(result.dq_bound[trial]), "k", lw=1.2, label=r"bound $\|\bar J_\otimes\|\,\|\Delta x_\otimes\|$")
    a2.plot(t, np.rad2deg(result.dq_max[trial]), lw=1.0, label=r"max$_j\ \Delta q_j$")
    a2.plot(t, np.rad2deg(result.dq_min[trial]), lw=1.0, label=r"min$_j\ \Delta q_j$")
    a2.set_ylabel("joint error [deg]\n(slides: mm x 57.3)")
    a2.set_xlabel("time [s]")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    flagged = _shade_flagged((a1, a2), result, trial)
    fig.suptitle("Error margins (" + _title(result, trial) + ")" + _flag_note(flagged), fontsize=10)
    fig.tight_layout()
    return fig


def paper_figures(result, outdir: str, trial: int = 0) -> list[str]:
    """Write fig2_joint_angles, fig3_markers, fig4_errors (PNG + PDF) for ``trial`` into ``outdir``."""
    os.makedirs(outdir, exist_ok=True)
    paths = []
    paths += save(plot_joint_angles(result, trial), os.path.join(outdir, f"fig2_joint_angles_trial{trial}"))
    paths += save(plot_markers(result, trial), os.path.join(outdir, f"fig3_markers_trial{trial}"))
    paths += save(plot_errors(result, trial), os.path.join(outdir, f"fig4_errors_trial{trial}"))
    return paths
