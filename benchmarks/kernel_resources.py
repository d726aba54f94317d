"""Registers and stack per thread of the step kernels on a GPU architecture, compiled here
(Warp's bundled NVRTC; no GPU needed). Prints JSON lines. Usage:

    python benchmarks/kernel_resources.py [--arch 90] [--kernel-code generic native] [--dtype float32]
        [--fast-math on off]

Registers decide how many threads a multiprocessor holds; stack (spill) bytes are local-memory
traffic. The figures are read from the compiled cubin (section flags and ``.nv.info`` attributes);
``code_sha256`` is the hash of a kernel's machine code: equal hashes from two commits mean the
kernel a GPU runs is the same (what was timed with one holds for the other). ``--fast-math``: the
kernels as ``SimSettings.fast_math`` builds them for a GPU (on, the default) or without it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import struct
import tempfile
from pathlib import Path

import warp as wp

from mdcwarp._warp import init, scalar_type
from mdcwarp.model import build_human
from mdcwarp.sim import kernels as SK
from mdcwarp.sim.plan import LEVEL_LANES, native_key

KERNELS = ("step_kernel", *dict.fromkeys(SK.SPLIT_KERNELS), *SK.LANES_KERNELS.values())
EIATTR_REGCOUNT, EIATTR_FRAME_SIZE, EIATTR_MIN_STACK_SIZE, EIATTR_MAX_STACK_SIZE = 0x2F, 0x11, 0x12, 0x23


def cubin_resources(blob: bytes) -> dict:
    """{'registers', 'frame_bytes', 'stack_bytes', 'code_bytes', 'code_sha256'} of the (single)
    kernel in an sm_XX cubin: the last two are the size and hash of its machine code (the .text
    section), so builds of two commits can be checked for identical kernels."""
    shoff = struct.unpack_from("<Q", blob, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", blob, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", blob, shoff + i * shentsize) for i in range(shnum)]
    names_off = secs[shstrndx][4]

    def name(s):
        return blob[names_off + s[0]: blob.index(b"\0", names_off + s[0])].decode()

    out = {"registers": 0, "frame_bytes": 0, "stack_bytes": 0, "code_bytes": 0, "code_sha256": ""}
    for s in secs:
        nm = name(s)
        if nm.startswith(".text."):
            out["registers"] = max(out["registers"], s[7] >> 24)
            out["code_bytes"] = s[5]
            out["code_sha256"] = hashlib.sha256(blob[s[4]: s[4] + s[5]]).hexdigest()
        if nm == ".nv.info":
            data, i = blob[s[4]: s[4] + s[5]], 0
            while i + 2 <= len(data):
                fmt, attr = data[i], data[i + 1]
                if fmt == 4:  # EIFMT_SVAL: u16 size, payload
                    size = struct.unpack_from("<H", data, i + 2)[0]
                    vals = struct.unpack_from(f"<{size // 4}I", data, i + 4)
                    if attr == EIATTR_REGCOUNT:
                        out["registers"] = max(out["registers"], vals[1])
                    elif attr == EIATTR_FRAME_SIZE:
                        out["frame_bytes"] = max(out["frame_bytes"], vals[1])
                    elif attr in (EIATTR_MIN_STACK_SIZE, EIATTR_MAX_STACK_SIZE):
                        out["stack_bytes"] = max(out["stack_bytes"], vals[1])
                    i += 4 + size
                elif fmt == 3:  # EIFMT_HVAL: u16 value
                    i += 4
                else:
                    i += 2
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arch", type=int, default=90)
    p.add_argument("--kernel-code", nargs="+", default=["generic", "native"], choices=["generic", "native"])
    p.add_argument("--dtype", default="float32")
    p.add_argument("--fast-math", nargs="+", default=["on"], choices=["on", "off"])
    a = p.parse_args(argv)
    init()
    s = scalar_type(a.dtype)
    key = native_key(build_human())
    with tempfile.TemporaryDirectory() as tmp:
        for tree, fm in ((tree, fm) for tree in a.kernel_code for fm in a.fast_math):
            fast = fm == "on"
            K = SK.step_kernels(s, key if tree == "native" else (), fast)
            for k in KERNELS:
                d = Path(tmp) / f"{k}_{tree}_{fm}"
                mod = getattr(K, k).module
                if k in SK.LANES_KERNELS.values():  # one trial per block of lanes: built for that block size
                    mod.options["block_dim"] = LEVEL_LANES
                path = wp.compile_aot_module(mod, arch=a.arch, module_dir=str(d), use_ptx=False)[0]
                res = cubin_resources(Path(path).read_bytes())
                print(json.dumps({"bench": "kernel_resources", "kernel": k, "kernel_code": tree, "fast_math": fast,
                                  "arch": f"sm_{a.arch}", "dtype": a.dtype, **res}), flush=True)


if __name__ == "__main__":
    main()
