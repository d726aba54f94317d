"""The paper's figures for any marker count: short titles, fig. 3 within 12 panels, legends outside
the axes, the legs in fig. 2 when they move, fig. 4 in degrees with the root's translation apart."""

import warnings

import numpy as np
import pytest

from mdcwarp import Reconstruction, TaskSpec, Trial, build_human, tai_chi
from mdcwarp.plot import figures as F


@pytest.fixture(scope="module")
def many():
    """41 markers at one level on 1.5 s of tai chi (float64, CPU)."""
    model = build_human()
    data = tai_chi(duration=1.5)
    return Reconstruction(model, data, [Trial(TaskSpec(levels=[list(model.marker_names)]))], device="cpu",
                          dtype="float64").run(progress=False)


def test_many_markers_give_readable_figures(many, tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fig3 = F.plot_markers(many, 0)
        fig2 = F.plot_joint_angles(many, 0)
        fig4 = F.plot_errors(many, 0)
        for fig, name in ((fig2, "f2"), (fig3, "f3"), (fig4, "f4")):
            F.save(fig, str(tmp_path / name))
    assert not [w for w in caught if "layout" in str(w.message).lower()], [str(w.message) for w in caught]
    panels = [ax for ax in fig3.axes if ax.get_visible()]
    assert len(panels) == 3 * F.FIG3_MARKERS == 12
    assert len(fig3._suptitle.get_text()) < 120 and "41 markers in 1 level" in fig3._suptitle.get_text()
    shown = F.fig3_markers(many, 0)
    rms = np.sqrt(np.nanmean(many.marker_error[0] ** 2, axis=0))
    worst = int(np.nanargmax(rms))
    assert worst in shown  # the worst tracked marker is among them
    # fig. 4: one line per level beyond 8 markers, legends outside their axes
    a1 = fig4.axes[0]
    assert [t.get_text() for t in a1.get_legend().get_texts()] == ["level 1 (41 markers, RMS)"]
    for ax in fig4.axes:
        leg = ax.get_legend()
        if leg is not None:
            assert leg.get_bbox_to_anchor().x0 >= ax.get_window_extent().x1 - 1  # outside, to the right
    assert fig4.axes[1].get_ylabel() == "joint error [deg]" and "root [mm]" in [ax.get_ylabel() for ax in fig4.axes]
    assert any(F.BOUND_NOTE in " ".join(t.get_text().split()) for t in fig4.texts)
    for fig in (fig2, fig3, fig4):  # fixed margins: every label, legend and note lies on the page
        inside(fig)


def inside(fig):
    """Every visible axis with its tick labels, labels and legend, the title and the notes of
    ``fig`` lie within its canvas, none clipped at an edge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()  # closed by save(): a fresh canvas of the same size
    fig.draw(renderer)
    page = fig.bbox
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in fig.texts]
    boxes += [(ax.get_ylabel() or "twin axis", ax.get_tightbbox(renderer)) for ax in fig.axes if ax.get_visible()]
    for what, box in boxes:
        assert page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1, \
            (what, box, page)
    axes = [ax.get_tightbbox(renderer) for ax in fig.axes if ax.get_visible()]
    assert fig._suptitle.get_window_extent(renderer).y0 >= max(b.y1 for b in axes) - 1  # the title clear of the axes
    for t in (t for t in fig.texts if t is not fig._suptitle):  # notes below the axes
        assert t.get_window_extent(renderer).y1 <= min(b.y0 for b in axes) + 1


def test_legs_appear_in_fig2_only_when_they_move(many):
    def with_legs(span_deg):
        angles = many.angles.copy()
        ramp = np.deg2rad(np.linspace(0.0, span_deg, angles.shape[1]))
        for s in "rl":
            for b in F.LEG_DOFS:
                angles[0, :, many.coord_names.index(f"{b}_{s}")] = ramp
        return type(many)(**{**many.__dict__, "angles": angles})

    rows = lambda r: {ax.get_ylabel().split("\n")[0] for ax in F.plot_joint_angles(r, 0).axes}  # noqa: E731
    assert {"knee flexion", "hip flexion", "elbow flexion"} <= rows(with_legs(30.0))
    still = rows(with_legs(1.0))
    assert "knee flexion" not in still and "elbow flexion" in still
