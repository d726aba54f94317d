"""Per-trial figures of a reconstruction (the paper's Fig. 2-4), matplotlib with the Agg backend."""

from __future__ import annotations

import os
import textwrap
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.skeleton import ROOT_FLOATING, SLIDE  # noqa: E402

__all__ = ["plot_joint_angles", "plot_markers", "plot_errors", "save", "paper_figures", "FIG3_MARKERS"]

ARM_DOFS = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion", "pronation",
            "wrist_flexion", "wrist_deviation")
LEG_DOFS = ("hip_flexion", "hip_abduction", "hip_rotation", "knee_flexion", "ankle_dorsiflexion", "ankle_inversion")
LEGS_MOVE_DEG = 5.0
"""[deg] fig. 2 shows the legs when one of their angles spans more than this (the legs are tracked)."""
FIG3_MARKERS = 4
"""Markers in fig. 3 by default (x, y, z each: 12 panels): the level-1 markers first, then the worst."""
FIG4_MARKER_LINES = 8
"""Up to this many controlled markers, fig. 4 draws one error line per marker; beyond, one per level."""
BOUND_NOTE = ("The bound covers the part of the joint error that the tracked markers determine, "
              "not the joints they leave free.")
ROOT_SLIDES = tuple(d.name for d in ROOT_FLOATING.dofs if d.kind == SLIDE)
"""The free root's translations: fig. 4 shows their error in mm, apart from the angles."""


PLOT_POINTS = 1500
"""Samples per line at most (a longer recording is drawn every k-th frame: a page shows no more,
and drawing and the PDFs stay fast)."""


def _text_inches(fig, text: str, prop) -> tuple[float, float]:
    """Width and height [inch] of one line of ``text`` (font metrics: nothing is drawn)."""
    w, h, _ = fig.canvas.get_renderer().get_text_width_height_descent(text, prop, ismath=text.count("$") >= 2)
    return w / fig.dpi, h / fig.dpi


def _lines_height(fig, text) -> float:
    """[inch] that the lines of a text artist take across their baseline direction."""
    lines = text.get_text().split("\n") if text.get_text() else []
    return sum(1.2 * _text_inches(fig, ln or "x", text.get_fontproperties())[1] for ln in lines)


def _ylabel_space(ax) -> float:
    """[inch] that ``ax``'s y tick labels and y label take beside it, measured from the tick
    strings its locator and formatter give for the final limits."""
    fig, axis = ax.figure, ax.yaxis
    lo, hi = sorted(axis.get_view_interval())
    slack = 1e-9 * (hi - lo)
    locs = [x for x in axis.get_majorticklocs() if lo - slack <= x <= hi + slack]
    tick = axis.get_major_ticks(1)[0]
    prop = tick.label1.get_fontproperties()
    labels = axis.get_major_formatter().format_ticks(locs) if locs else []
    width = max((_text_inches(fig, t, prop)[0] for t in labels if t), default=0.0)
    pads = tick.get_tick_padding() + tick.get_pad() + axis.labelpad  # [pt]
    return width + _lines_height(fig, axis.label) + pads / 72.0 + 0.04


def _xlabel_space(ax) -> float:
    """[inch] below ``ax`` for its x tick labels and x label."""
    fig, axis = ax.figure, ax.xaxis
    tick = axis.get_major_ticks(1)[0]
    pads = tick.get_tick_padding() + tick.get_pad() + axis.labelpad
    return 1.2 * _text_inches(fig, "0", tick.label1.get_fontproperties())[1] + _lines_height(fig, axis.label) + pads / 72.0


def _legend_width(leg) -> float:
    return leg.get_window_extent(leg.figure.canvas.get_renderer()).width / leg.figure.dpi if leg else 0.0


def _layout(fig, grid, right: float, hgap: float, below: float = 0.0) -> float:
    """Place the axes ``grid`` (rows x columns, hidden cells allowed) with margins [inch] measured
    from the texts around them: the y labels of the first column on the left and of each further
    column as the gap before it, the title above, the x labels (and ``below``) at the bottom,
    ``right`` as given. Returns an axis' width [inch].

    Measured rather than solved by matplotlib's layout engines: those lay out every text of the
    figure in an extra pass, as long again as drawing it."""
    grid = np.asarray(grid, dtype=object).reshape(len(grid), -1)
    nrow, ncol = grid.shape
    column = [[ax for ax in grid[:, c] if ax.get_visible()] for c in range(ncol)]
    width, height = fig.get_size_inches()
    if fig._suptitle:
        fig._suptitle.set(y=1.0 - 0.08 / height, va="top")
    for _ in range(2):  # the tick labels follow the axes' size: measure again once placed
        left = max(_ylabel_space(ax) for ax in column[0]) + 0.04
        wgap = max((_ylabel_space(ax) for col in column[1:] for ax in col), default=0.0) + 0.12
        top = (_lines_height(fig, fig._suptitle) + 0.08 if fig._suptitle else 0.0) + 0.12
        bottom = max(_xlabel_space(ax) for ax in grid[-1]) + below + 0.06
        aw = (width - left - right - (ncol - 1) * wgap) / ncol
        ah = (height - top - bottom - (nrow - 1) * hgap) / nrow
        fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                            top=1.0 - top / height, wspace=wgap / aw if ncol > 1 else 0.0,
                            hspace=hgap / ah if nrow > 1 else 0.0)
    return aw


def _frames(result) -> slice:
    return slice(None, None, max(1, -(-len(result.time) // PLOT_POINTS)))


def save(fig, path_stem: str, formats=("png", "pdf")) -> list[str]:
    """Save ``fig`` as ``path_stem.png`` and ``.pdf``; returns the paths."""
    out = []
    for ext in formats:
        p = f"{path_stem}.{ext}"
        fig.savefig(p, dpi=150)  # no tight box: that would draw the figure twice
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


def _title(result, trial) -> str:
    """Short: the trial and its hierarchy (spelt out up to six markers, else counted)."""
    levels = result.trials[trial].tasks.levels
    n = sum(len(lv) for lv in levels)
    if n <= 6:
        return f"trial {trial}: " + " > ".join("{" + ", ".join(lv) + "}" for lv in levels)
    return f"trial {trial}: {n} markers in {len(levels)} level{'s' if len(levels) > 1 else ''}"


def _moves(result, trial, names) -> bool:
    idx = [result.coord_names.index(n) for n in names if n in result.coord_names]
    a = np.rad2deg(result.angles[trial][:, idx])
    with np.errstate(invalid="ignore"):
        return bool(idx) and bool(np.nanmax(np.nanmax(a, 0) - np.nanmin(a, 0)) > LEGS_MOVE_DEG)


def plot_joint_angles(result, trial: int = 0):
    """Fig. 2: arm angles [deg] over time, and the legs' when they move (reconstructed; truth dashed)."""
    dofs = list(ARM_DOFS)
    if _moves(result, trial, [f"{b}_{s}" for b in LEG_DOFS for s in "rl"]):
        dofs += LEG_DOFS
    dofs = [b for b in dofs if f"{b}_r" in result.coord_names]
    ncol = 2 if len(dofs) > 8 else 1  # arms and legs side by side
    nrow = -(-len(dofs) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.5 * ncol + 1.5, 1.45 * nrow + 1), sharex=True, squeeze=False)
    f = _frames(result)
    t = result.time[f]
    for k, base in enumerate(dofs):
        ax = axes[k % nrow, k // nrow]
        for side, color in (("r", "tab:blue"), ("l", "tab:orange")):
            i = result.coord_names.index(f"{base}_{side}")
            ax.plot(t, np.rad2deg(result.angles[trial, f, i]), lw=1.3, color=color, label="right" if side == "r" else "left")
            if result.angles_true is not None:
                ax.plot(t, np.rad2deg(result.angles_true[trial, f, i]), "--", lw=0.9, color="k" if side == "r" else "0.45",
                        label=f"truth ({'right' if side == 'r' else 'left'})")
        ax.set_ylabel(f"{base.replace('_', ' ')}\n[deg]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for k in range(len(dofs), nrow * ncol):  # an empty cell when the count is odd
        axes[k % nrow, k // nrow].set_visible(False)
    for col in range(ncol):
        last = axes[min(nrow, len(dofs) - col * nrow) - 1, col]
        last.set_xlabel("time [s]")
        last.xaxis.set_tick_params(labelbottom=True)
    leg = axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    flagged = _shade_flagged(axes, result, trial)
    fig.suptitle("Joint angles (" + _title(result, trial) + ")" + _flag_note(flagged), fontsize=10)
    aw = _layout(fig, axes, right=_legend_width(leg) + 0.25, hgap=0.12)
    leg.set_bbox_to_anchor((1.0 + 0.1 / aw, 1.0), transform=axes[0, -1].transAxes)
    return fig


def _controlled(result, trial):
    lev = result.controlled[trial]
    idx = [int(i) for i in np.flatnonzero(lev > 0)]
    return sorted(idx, key=lambda i: (lev[i], i))


def fig3_markers(result, trial: int = 0, count: int = FIG3_MARKERS) -> list[int]:
    """The markers fig. 3 shows: the level-1 markers, then the worst tracked (RMS error), ``count`` in all."""
    idx = _controlled(result, trial)
    lev = result.controlled[trial]
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rms = np.sqrt(np.nanmean(result.marker_error[trial] ** 2, axis=0))
    first = [i for i in idx if lev[i] == 1][: max(1, count // 2)]
    rest = sorted((i for i in idx if i not in first), key=lambda i: -np.nan_to_num(rms[i], nan=-1.0))
    return first + rest[: count - len(first)]


def plot_markers(result, trial: int = 0, markers=None):
    """Fig. 3: tracked vs goal trajectory (x, y, z [m]) of the controlled markers ``markers``
    (indices; default :func:`fig3_markers`: at most 12 panels)."""
    idx = fig3_markers(result, trial) if markers is None else list(markers)
    total = len(_controlled(result, trial))
    fig, axes = plt.subplots(len(idx), 3, figsize=(10, 1.9 * len(idx) + 1), sharex=True, squeeze=False)
    f = _frames(result)
    t = result.time[f]
    for r, m in enumerate(idx):
        for c, axn in enumerate("xyz"):
            ax = axes[r, c]
            ax.plot(t, result.marker_goal[trial, f, m, c], "k--", lw=1.0, label="goal")
            ax.plot(t, result.marker_tracked[trial, f, m, c], lw=1.3, alpha=0.85, label="tracked")
            ax.set_ylabel(f"{result.marker_names[m]} {axn} [m]\n(level {result.controlled[trial, m]})", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    leg = axes[0, 2].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    flagged = _shade_flagged(axes, result, trial)
    shown = "" if len(idx) == total else f"; {len(idx)} of {total}: level 1 and the worst tracked"
    fig.suptitle("Markers, tracked vs goal (" + _title(result, trial) + shown + ")" + _flag_note(flagged), fontsize=10)
    aw = _layout(fig, axes, right=_legend_width(leg) + 0.25, hgap=0.15)
    leg.set_bbox_to_anchor((1.0 + 0.1 / aw, 1.0), transform=axes[0, 2].transAxes)
    return fig


def plot_errors(result, trial: int = 0):
    """Fig. 4: marker errors [mm] (per marker, or per level beyond ``FIG4_MARKER_LINES`` markers),
    the joint-error estimate of the rotations [deg] with its bound, and of the root's translation [mm]."""
    idx = _controlled(result, trial)
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, height_ratios=(3, 3, 1.4))
    f = _frames(result)
    t = result.time[f]
    if len(idx) <= FIG4_MARKER_LINES:
        for m in idx:
            a1.plot(t, 1e3 * result.marker_error[trial, f, m], lw=1.1,
                    label=f"{result.marker_names[m]} (level {result.controlled[trial, m]})")
    else:
        for k in range(result.level_error.shape[2]):
            n = int(np.sum(result.controlled[trial] == k + 1))
            if n:
                a1.plot(t, 1e3 * result.level_error[trial, f, k], lw=1.1, label=f"level {k + 1} ({n} markers, RMS)")
    a1.set_ylabel("marker error [mm]")
    a1.set_yscale("log")
    a1.grid(alpha=0.3, which="both")
    a1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    rot = [j for j, n in enumerate(result.dof_names) if n not in ROOT_SLIDES]
    slides = [j for j, n in enumerate(result.dof_names) if n in ROOT_SLIDES]
    dq = result.dq[trial, f]
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        bound = np.rad2deg(result.dq_bound[trial, f])
        hi = np.rad2deg(np.nanmax(dq[:, rot], axis=1))
        lo = np.rad2deg(np.nanmin(dq[:, rot], axis=1))
        a2.plot(t, hi, lw=1.0, label="max over joints of Δq")
        a2.plot(t, lo, lw=1.0, label="min over joints of Δq")
        b2 = a2.twinx()  # the bound has its own scale: on real data it is far above the estimate
        b2.plot(t, bound, "k", lw=1.0, alpha=0.8, label="bound ‖J̄⊗‖ ‖Δx⊗‖ (right axis)")
        if slides:
            a3.plot(t, 1e3 * np.nanmax(np.abs(dq[:, slides]), axis=1), lw=1.0, color="tab:green",
                    label=r"max over the root's translations")
        spread = np.nanpercentile(np.abs(np.concatenate([hi, lo])), 99.5) if np.isfinite(hi).any() else np.nan
        top = np.nanpercentile(bound, 99.5) if np.isfinite(bound).any() else np.nan
    if np.isfinite(spread) and spread > 0:  # spikes (the settle phase, a re-seat) would flatten the rest
        a2.set_ylim(-1.2 * spread, 1.2 * spread)
    if np.isfinite(top) and top > 0:
        b2.set_ylim(0.0, 1.2 * top)
    a2.set_ylabel("joint error [deg]")
    b2.set_ylabel("bound [deg]")
    a2.grid(alpha=0.3)
    lines = a2.get_lines() + b2.get_lines()
    a2.legend(lines, [ln.get_label() for ln in lines], fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    a3.set_ylabel("root [mm]")
    a3.grid(alpha=0.3)
    if slides:
        a3.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.0)
    a3.set_xlabel("time [s]")
    flagged = _shade_flagged((a1, a2, a3), result, trial)
    fig.suptitle("Error margins (" + _title(result, trial) + ")" + _flag_note(flagged), fontsize=10)
    note = ("Joint errors are the estimate Δq = J̄⊗ Δx⊗ (eq. 14-17); the bound's norm runs over every DoF "
            "(rad and m); the axes stop at the 99.5th percentile. " + BOUND_NOTE)
    width, height = fig.get_size_inches()
    caption = fig.text(0.1 / width, 0.08 / height, textwrap.fill(note, 140), fontsize=7, ha="left", va="bottom")
    legends = [ax.get_legend() for ax in (a1, a2, a3)]
    beside = _ylabel_space(b2) + 0.1  # legends right of the bound's tick labels and label
    aw = _layout(fig, [[a1], [a2], [a3]], right=beside + max(map(_legend_width, legends)) + 0.1, hgap=0.2,
                 below=_lines_height(fig, caption) + 0.12)
    for ax, leg in zip((a1, a2, a3), legends):
        if leg is not None:
            leg.set_bbox_to_anchor((1.0 + beside / aw, 1.0), transform=ax.transAxes)
    return fig


def paper_figures(result, outdir: str, trial: int = 0) -> list[str]:
    """Write fig2_joint_angles, fig3_markers, fig4_errors (PNG + PDF) for ``trial`` into ``outdir``."""
    os.makedirs(outdir, exist_ok=True)
    paths = []
    paths += save(plot_joint_angles(result, trial), os.path.join(outdir, f"fig2_joint_angles_trial{trial}"))
    paths += save(plot_markers(result, trial), os.path.join(outdir, f"fig3_markers_trial{trial}"))
    paths += save(plot_errors(result, trial), os.path.join(outdir, f"fig4_errors_trial{trial}"))
    return paths
