"""Native code: the step's tree solves and controller loops as C++ generated for one skeleton.

The generic Warp functions walk the tree at run time (``i = parent[i]``), so every step of a walk
waits for the previous load; here the same algorithms are written out for a fixed parent array
(``tree``: straight-line code, every index a constant, vectors in registers) and the support
loops of the controller four iterations at a time (``loops``). ``funcs`` wraps the generated code
as ``wp.func_native`` functions with the generic functions' signatures, built once per scalar
type and skeleton. Same arithmetic as the generic code (tests/test_native.py compares every
function on trees of odd shapes, float32 and float64; benchmarks/README.md gives what it buys on
the CPU and the GPU, where ``SimSettings.kernel_code='native'`` is the default).
"""

from .funcs import loop_funcs, tree_funcs

__all__ = ["tree_funcs", "loop_funcs"]
