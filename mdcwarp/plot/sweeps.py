"""Sweep comparisons: gain heatmaps, per-level errors by hierarchy, error versus scale factor."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_gain_heatmap", "plot_hierarchies", "plot_scale_curve"]


def plot_gain_heatmap(rows: list[dict], x: str = "kp", y: str = "kv", metric: str = "rms_controlled_mm"):
    """Heatmap of ``metric`` over the (x, y) grid of a gain sweep (log colour scale, best cell marked)."""
    xs = sorted({r["params"][x] for r in rows})
    ys = sorted({r["params"][y] for r in rows})
    Z = np.full((len(ys), len(xs)), np.nan)
    rec = np.zeros_like(Z, bool)
    for r in rows:
        v = r.get(metric, np.nan) if r["status"] in ("ok", "recovered") else np.nan
        Z[ys.index(r["params"][y]), xs.index(r["params"][x])] = v
        rec[ys.index(r["params"][y]), xs.index(r["params"][x])] = r["status"] == "recovered"
    fig, ax = plt.subplots(figsize=(7, 5.5), layout="constrained")
    with np.errstate(invalid="ignore", divide="ignore"):
        im = ax.imshow(np.log10(Z), origin="lower", cmap="viridis_r", aspect="auto")
    for i in range(len(ys)):
        for j in range(len(xs)):
            ax.text(j, i, "div." if np.isnan(Z[i, j]) else f"{Z[i, j]:.3g}" + (" r" if rec[i, j] else ""), ha="center",
                    va="center", fontsize=6.5,
                    color="w" if np.isnan(Z[i, j]) else "k")
    if np.isfinite(Z).any():
        bi, bj = np.unravel_index(np.nanargmin(Z), Z.shape)
        ax.add_patch(plt.Rectangle((bj - 0.5, bi - 0.5), 1, 1, fill=False, ec="r", lw=2))
    unit = {"kp": "[1/s$^2$]", "kv": "[1/s]", "posture_kp": "[1/s$^2$]", "posture_kv": "[1/s]"}
    ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
    ax.set_xlabel(f"{x} {unit.get(x, '')}")
    ax.set_ylabel(f"{y} {unit.get(y, '')}")
    cb = fig.colorbar(im, ax=ax)
    cb.set_label(f"log$_{{10}}$ {metric.replace('_mm', '')} [mm]")
    ax.set_title(f"RMS marker error of the controlled markers (after 0.5 s)\nover the {x} x {y} grid; red: best; r: re-seated (tracked frames only); div.: diverged", fontsize=9)
    return fig


def plot_hierarchies(rows: list[dict], top: int | None = None):
    """Per-level RMS error [mm] for each hierarchy (ordering/grouping), best first."""
    ok = [r for r in rows if r["status"] == "ok"]
    ok.sort(key=lambda r: r["rms_controlled_mm"])
    if top:
        ok = ok[:top]
    L = max(int(k[len("rms_level"):-len("_mm")]) for r in ok for k in r if k.startswith("rms_level"))
    fig, ax = plt.subplots(figsize=(8, 0.22 * len(ok) + 1.5), layout="constrained")
    y = np.arange(len(ok))
    allv = []
    for k in range(1, L + 1):
        vals = np.array([r.get(f"rms_level{k}_mm", np.nan) for r in ok])
        ax.plot(vals, y, "o", ms=4, label=f"level {k}")
        allv.append(vals)
    ax.plot([r["rms_controlled_mm"] for r in ok], y, "k|", ms=9, label="all controlled")
    v = np.concatenate(allv)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size:
        ax.set_xlim(v.min() / 1.5, v.max() * 1.5)
    ax.set_yticks(y, [r["params"].get("hierarchy", "") for r in ok], fontsize=6.5)
    ax.set_ylim(len(ok) - 0.5, -0.5)
    ax.set_xscale("log")
    ax.set_xlabel("RMS marker error per level [mm] (after 0.5 s)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3, which="both")
    ax.set_title("Marker grouping and priority order (best overall first)", fontsize=9)
    return fig


def plot_scale_curve(rows: list[dict], key: str = "stature_scale"):
    """RMS marker error [mm] of the controlled and of all markers versus a scale factor."""
    ok = sorted([r for r in rows if r["status"] == "ok" and key in r["params"]], key=lambda r: r["params"][key])
    s = [r["params"][key] for r in ok]
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    ax.plot(s, [r["rms_controlled_mm"] for r in ok], "o-", label="controlled markers")
    ax.plot(s, [r["rms_all_mm"] for r in ok], "s--", label="all markers")
    ax.set_xlabel(f"{key.replace('_', ' ')} (reconstruction model / default)")
    ax.set_ylabel("RMS marker error [mm] (after 0.5 s)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Tracking error versus model scaling", fontsize=9)
    return fig
