"""Stick-figure animation of a reconstructed trial with goal and tracked markers (GIF or MP4)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402

__all__ = ["animation_frames", "animate_trial"]


def animation_frames(result, trial: int = 0, fps: float = 15.0, max_frames: int = 600) -> np.ndarray:
    """Indices of the recorded frames of ``trial`` an animation at ``fps`` shows (finite ones)."""
    step = max(1, int(round((1.0 / np.diff(result.time[:2])[0]) / fps)))
    return np.flatnonzero(np.isfinite(result.q[trial, :, 0]))[::step][:max_frames]


def animate_trial(result, frames: np.ndarray, segments: np.ndarray, segment_parent, path: str, trial: int = 0,
                  fps: float = 15.0) -> str:
    """Write an animation of ``trial`` to ``path`` (.gif through Pillow, .mp4 through ffmpeg):
    ``frames`` from :func:`animation_frames`, ``segments`` (K, nseg, 3) [m] the segment origins
    at those frames (``Dynamics.segment_positions``), ``segment_parent`` the model's tree."""
    seg = segments
    bones = [(int(p), s) for s, p in enumerate(segment_parent) if p >= 0]
    goal = result.marker_goal[trial, frames]
    tracked = result.marker_tracked[trial, frames]
    ctrl = result.controlled[trial] > 0
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    pts = np.concatenate([seg.reshape(-1, 3), tracked.reshape(-1, 3)])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    c = 0.5 * (pts.min(0) + pts.max(0))
    r = 0.55 * (pts.max(0) - pts.min(0)).max()
    lines = [ax.plot([], [], [], "-", color="0.3", lw=2)[0] for _ in bones]
    tr_dots = ax.plot([], [], [], "o", ms=3, color="tab:blue", label="tracked")[0]
    go_dots = ax.plot([], [], [], "x", ms=5, color="tab:red", label="goal (controlled)")[0]
    title = ax.set_title("")
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)

    def draw(k):
        for ln, (p, s) in zip(lines, bones):
            a, b = seg[k, p], seg[k, s]
            ln.set_data_3d([a[0], b[0]], [a[1], b[1]], [a[2], b[2]])
        tr_dots.set_data_3d(tracked[k, :, 0], tracked[k, :, 1], tracked[k, :, 2])
        g = goal[k, ctrl]
        go_dots.set_data_3d(g[:, 0], g[:, 1], g[:, 2])
        title.set_text(f"trial {trial}, t = {result.time[frames[k]]:.2f} s")
        return lines + [tr_dots, go_dots, title]

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), interval=1000.0 / fps, blit=False)
    writer = animation.PillowWriter(fps=fps) if str(path).endswith(".gif") else animation.FFMpegWriter(fps=fps)
    anim.save(path, writer=writer)
    plt.close(fig)
    return path
