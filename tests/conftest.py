import os
import sys
from pathlib import Path

# The suite runs one xdist worker per core, and each worker's BLAS would start a thread per core of
# its own that spins against the other worker's, slowing the numpy-heavy subject fits several-fold:
# one BLAS thread per process, set here in the parent before the workers (and the jobs they start)
# import numpy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("MDCWARP_SHARED_DATA", ROOT.parent / "shared" / "data"))


def devices():
    """CPU always; CUDA where a GPU is present (tests then run once per device)."""
    from mdcwarp._warp import init

    init()
    import warp as wp

    out = ["cpu"]
    if wp.get_cuda_device_count() > 0:
        out.append("cuda:0")
    return out


STEP_DTYPE = {"cpu": "float64", "cuda:0": "float32"}
"""Scalar type the step tests run in per device: float64 on the CPU (tight comparisons), the GPU's
production float32 there (native split kernels, CUDA graph, fast math, trial-minor layout)."""


def step_devices():
    """(device, dtype) pairs the step tests are parametrised over."""
    return [(d, STEP_DTYPE[d]) for d in devices()]


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def shared_data():
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent (set MDCWARP_SHARED_DATA)")
    return DATA


def random_q(model, T, rng, scale=1.0):
    """(T, nq) position states from uniform anatomical coordinates in [-scale, scale] [rad | m]."""
    return model.q_from_coordinates(rng.uniform(-scale, scale, (T, len(model.coord_names))))


def write_trc(path, data):
    """MarkerData as an OpenSim TRC (mm, y up), tab separated."""
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # z up -> y up
    xyz = 1e3 * data.xyz @ R.T
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{data.rate}\t{data.rate}\t{data.nframes}\t{len(data.labels)}\tmm\t{data.rate}\t1\t{data.nframes}",
             "Frame#\tTime\t" + "\t\t\t".join(data.labels),
             "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(data.labels))), ""]
    for f in range(data.nframes):
        lines.append("\t".join([str(f + 1), f"{f / data.rate:.5f}"] + [f"{v:.4f}" for v in xyz[f].ravel()]))
    Path(path).write_text("\n".join(lines) + "\n")
