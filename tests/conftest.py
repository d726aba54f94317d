import os
import sys
from pathlib import Path

import numpy as np
import pytest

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


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def shared_data():
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent (set MDCWARP_SHARED_DATA)")
    return DATA
