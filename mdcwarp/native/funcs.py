"""The generated code as Warp functions (``wp.func_native``), one set per scalar type (and per
skeleton for the tree solves), with the argument lists of the generic functions they replace."""

# no `from __future__ import annotations`: Warp reads the function annotations as types
from types import SimpleNamespace

import warp as wp

from .._warp import per_scalar
from ..types import structs
from . import loops, tree

__all__ = ["tree_funcs", "loop_funcs"]


def _tree_funcs(scalar, parent: tuple, marker_links: tuple):
    """Tree solves for the skeleton ``parent`` (tuple of parent indices, -1 = world); the marker
    rows have one straight-line case per link in ``marker_links`` (``marker_rows`` returns 0 for another
    link, and the caller takes the generic path)."""
    vec3 = structs(scalar).vec3
    sn = tree.snippets(parent, tree.ctype(scalar), marker_links)

    @wp.func_native(sn["ltdl_inplace"])
    def ltdl_inplace(Lt: wp.array2d(dtype=scalar)) -> scalar: ...

    @wp.func_native(sn["ltdl_solve"])
    def ltdl_solve(Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar)): ...

    @wp.func_native(sn["whiten"])
    def whiten(Lt: wp.array2d(dtype=scalar), x: wp.array(dtype=scalar), out: wp.array(dtype=scalar)): ...

    @wp.func_native(sn["unwhiten"])
    def unwhiten(Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar), out: wp.array(dtype=scalar)): ...

    @wp.func_native(sn["whitened_force"])
    def whitened_force(Lt: wp.array2d(dtype=scalar), z: wp.array(dtype=scalar), out: wp.array(dtype=scalar)): ...

    @wp.func_native(sn["marker_rows"])
    def marker_rows(sw: wp.array(dtype=vec3), sv: wp.array(dtype=vec3), x: vec3, Lt: wp.array2d(dtype=scalar),
                    leaf: int, J: wp.array2d(dtype=scalar), row: int, z: wp.array(dtype=scalar),
                    zq: wp.array(dtype=scalar), dz: wp.array(dtype=scalar), dzq: wp.array(dtype=scalar),
                    nrm: wp.array(dtype=scalar)) -> int: ...

    return SimpleNamespace(ltdl_inplace=ltdl_inplace, ltdl_solve=ltdl_solve, whiten=whiten, unwhiten=unwhiten,
                           whitened_force=whitened_force, marker_rows=marker_rows)


tree_funcs = per_scalar(_tree_funcs)


def _loop_funcs(scalar):
    """The controller's support loops and small dense solves (skeleton-independent)."""
    ctype = tree.ctype(scalar)

    @wp.func_native(loops.dot_sup(ctype))
    def dot_sup(a: wp.array(dtype=scalar), b: wp.array(dtype=scalar), sup: wp.array(dtype=wp.int32), k0: int,
                ns: int) -> scalar: ...

    @wp.func_native(loops.sub_sup(ctype))
    def sub_sup(y: wp.array(dtype=scalar), cf: scalar, x: wp.array(dtype=scalar), sup: wp.array(dtype=wp.int32),
                k0: int, ns: int): ...

    @wp.func_native(loops.add2_sup(ctype))
    def add2_sup(y1: wp.array(dtype=scalar), c1: scalar, y2: wp.array(dtype=scalar), c2: scalar,
                 x: wp.array(dtype=scalar), sup: wp.array(dtype=wp.int32), k0: int, ns: int): ...

    @wp.func_native(loops.mgs_rows(ctype))
    def mgs_rows(J: wp.array2d(dtype=scalar), r: int, p: int, rn: wp.array(dtype=scalar), Rk: wp.array(dtype=scalar),
                 u: wp.array(dtype=scalar), sup: wp.array(dtype=wp.int32), ulo: int, uhi: int,
                 lo: wp.array(dtype=wp.int32), hi: wp.array(dtype=wp.int32), book: int, first: int,
                 stride: int): ...

    @wp.func_native(loops.proj_off(ctype))
    def proj_off(y: wp.array(dtype=scalar), V: wp.array2d(dtype=scalar), a0: int, a1: int,
                 sup: wp.array(dtype=wp.int32), k0: int, ns: int): ...

    @wp.func_native(loops.cholesky(ctype))
    def cholesky(M: wp.array2d(dtype=scalar), Lc: wp.array2d(dtype=scalar), k: int, lam2: scalar, lane: int,
                 lanes: int): ...

    @wp.func_native(loops.cho_solve(ctype))
    def cho_solve(Lc: wp.array2d(dtype=scalar), k: int, x: wp.array(dtype=scalar)): ...

    @wp.func_native(loops.gram_rhs(ctype))
    def gram_rhs(Rc: wp.array2d(dtype=scalar), k: int, r: int, G: wp.array2d(dtype=scalar),
                 ea: wp.array(dtype=scalar), ep: wp.array(dtype=scalar), ya: wp.array(dtype=scalar),
                 yp: wp.array(dtype=scalar), first: int, stride: int): ...

    return SimpleNamespace(dot_sup=dot_sup, sub_sup=sub_sup, add2_sup=add2_sup, mgs_rows=mgs_rows, proj_off=proj_off,
                           cholesky=cholesky, cho_solve=cho_solve, gram_rhs=gram_rhs)


loop_funcs = per_scalar(_loop_funcs)
