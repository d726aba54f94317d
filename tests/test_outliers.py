"""Samples that break a rigid body are found (swaps, spikes) and nothing else is: ground truth from
injected faults on synthetic motion, and the shipped recordings."""

import numpy as np
import pytest

from mdcwarp import build_human, tai_chi
from mdcwarp.data.outliers import drop_rigid_outliers, rigid_outliers
from mdcwarp.data.readers import read_markers


@pytest.fixture(scope="module")
def model():
    return build_human()


@pytest.mark.parametrize("noise_mm", [0.0, 5.0, 10.0])
def test_clean_motion_has_no_outlier(model, noise_mm):
    data = tai_chi(duration=6.0, noise_mm=noise_mm, gen_model=model, seed=3)
    assert rigid_outliers(data, model.marker_groups).count == 0


def test_injected_swap_and_spike_are_found_exactly(model):
    data = tai_chi(duration=20.0, noise_mm=2.0, gen_model=model, seed=4)  # the faults: < 1 % of the frames
    xyz = data.xyz.copy()
    lfwt, lbwt, rwra = (data.labels.index(m) for m in ("LFWT", "LBWT", "RWRA"))
    truth = np.zeros(xyz.shape[:2], bool)
    xyz[100:109, lfwt] = data.xyz[100:109, data.labels.index("LTHI")]  # relabelled: LFWT follows the thigh marker
    truth[100:109, lfwt] = True
    xyz[200, rwra] += [0.0, 0.0, 0.08]  # one frame, 8 cm off
    truth[200, rwra] = True
    xyz[300:305, lbwt] = np.nan  # a gap is not an outlier (and its partners stay judged)
    faulty = type(data)(data.labels, data.rate, xyz, data.source)
    found = rigid_outliers(faulty, model.marker_groups)
    np.testing.assert_array_equal(found.mask, truth)
    cleaned, _ = drop_rigid_outliers(faulty, model.marker_groups)
    assert np.isnan(cleaned.xyz[truth]).all() and np.array_equal(cleaned.valid, faulty.valid & ~truth)
    assert np.array_equal(faulty.xyz, xyz, equal_nan=True)  # the input is left as it was


def test_a_marker_that_moves_on_its_segment_all_along_is_left_alone(model):
    """Skin motion or a toe marker on a rigid foot: the pair's own spread sets its tolerance."""
    data = tai_chi(duration=10.0, gen_model=model, seed=5)
    xyz = data.xyz.copy()
    i = data.labels.index("LFWT")
    xyz[:, i, 2] += 0.06 * np.sin(2 * np.pi * 1.5 * data.time)  # 6 cm up and down, all the time
    moved = type(data)(data.labels, data.rate, xyz, data.source)
    assert rigid_outliers(moved, model.marker_groups).count == 0
    xyz[400, i, 0] += 0.3  # a 30 cm jump on top of that is still found
    jumped = type(data)(data.labels, data.rate, xyz, data.source)
    assert rigid_outliers(jumped, model.marker_groups).frames() == {"LFWT": np.array([400])}


def test_shipped_recordings(shared_data):
    """On the shipped files only the few glitches of CMU 135_02 (a pelvis marker off its segment by
    up to 4 cm around frame 720; a wrist marker 26 cm off its partner around frame 3877) break a
    rigid body; the others have none."""
    for path, markerset in (("cmu/85_02.c3d", "cmu41"), ("opensim/Hamner/subject02_running.trc", "delaware"),
                            ("opensim/Hamner/subject02_static.trc", "delaware"), ("bmc/Gait.c3d", "bmc_gait")):
        with pytest.warns(UserWarning) if "Gait" in path or "running" in path else _nothing():
            data = read_markers(str(shared_data / path))
        assert rigid_outliers(data, build_human(markerset=markerset).marker_groups).count == 0, path
    data = read_markers(str(shared_data / "cmu/135_02.c3d"))
    found = rigid_outliers(data, build_human(markerset="cmu41").marker_groups)
    assert 0 < found.count < 1e-3 * data.valid.sum()
    frames = found.frames()
    assert set(range(717, 726)) <= set(frames["LFWT"]) and {3877, 3878, 3879} <= set(frames["RWRA"])


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
