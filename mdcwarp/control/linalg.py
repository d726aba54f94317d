"""Small linear algebra of the controller, generic over the scalar type: products and updates over
the support index list (the DoFs some controlled marker moves), one modified Gram-Schmidt step
over a level's rows, projection off an orthonormal basis, cyclic Jacobi eigenvalues, and the
Cholesky factor, solve and Gram products of a level's small dense system.

``GENERIC_LOOPS`` names the ones a native build replaces (:func:`mdcwarp.native.loop_funcs`).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from types import SimpleNamespace
from typing import Any

import warp as wp

__all__ = ["block_lanes", "block_sync", "one_lane", "no_sync", "dot_rows", "dot_sup", "sub_sup", "add2_sup", "mgs_rows", "proj_off", "jacobi_eigvals", "cholesky", "gram_entry", "gram_rhs", "cho_solve", "GENERIC_LOOPS"]


@wp.func_native("WP_TILE_SYNC();")
def block_sync():
    """Barrier of the thread block (``__syncthreads`` on a GPU; on the CPU, the fibers of a block
    when ``wp.config.enable_cpu_blocks`` is on, else a single thread has nothing to wait for)."""
    ...


@wp.func
def no_sync():
    """The barrier of a block of one thread."""
    pass


@wp.func
def block_lanes():
    """Threads of the block that share a trial."""
    return wp.block_dim()


@wp.func
def one_lane():
    """One thread per trial (a constant, so the one-thread build folds the lane logic away)."""
    return 1


@wp.func
def dot_rows(a: wp.array(dtype=Any), b: wp.array(dtype=Any), n: int):
    s = type(a).dtype(0.0)
    for i in range(n):
        s += a[i] * b[i]
    return s


@wp.func
def dot_sup(a: wp.array(dtype=Any), b: wp.array(dtype=Any), sup: wp.array(dtype=wp.int32), k0: int, ns: int):
    """a . b over support entries k0..ns-1 (the DoFs outside the support are zero in every task
    row and basis vector; the first k0 entries may be skipped where one side is zero there)."""
    s = type(a).dtype(0.0)
    for k in range(k0, ns):
        i = sup[k]
        s += a[i] * b[i]
    return s


@wp.func
def sub_sup(y: wp.array(dtype=Any), cf: Any, x: wp.array(dtype=Any), sup: wp.array(dtype=wp.int32), k0: int,
            ns: int):
    """y -= cf x over support entries k0..ns-1."""
    for k in range(k0, ns):
        i = sup[k]
        y[i] = y[i] - cf * x[i]


@wp.func
def add2_sup(y1: wp.array(dtype=Any), c1: Any, y2: wp.array(dtype=Any), c2: Any,
             x: wp.array(dtype=Any), sup: wp.array(dtype=wp.int32), k0: int, ns: int):
    """y1 += c1 x and y2 += c2 x over support entries k0..ns-1 (x read once)."""
    for k in range(k0, ns):
        i = sup[k]
        xi = x[i]
        y1[i] = y1[i] + c1 * xi
        y2[i] = y2[i] + c2 * xi


@wp.func
def mgs_rows(J: wp.array2d(dtype=Any), r: int, p: int, rn: wp.array(dtype=Any), Rk: wp.array(dtype=Any),
             u: wp.array(dtype=Any), sup: wp.array(dtype=wp.int32), ulo: int, uhi: int,
             lo: wp.array(dtype=wp.int32), hi: wp.array(dtype=wp.int32), book: int, first: int, stride: int):
    """One Gram-Schmidt step on rows first, first + stride, ... < r of J (row p skipped; each
    row's update depends on that row and u only, so lanes of a block may share the rows out by
    stride): J[a] -= (J[a] . u) u, with
    u zero outside support positions ulo..uhi-1 and row a outside lo[a]..hi[a]-1: the
    products run over the overlap only (a row that does not overlap u has coefficient 0
    exactly), and a row's range grows by u's when it is updated. ``book`` 1 (pivoting): only
    rows with rn[a] > 0, the coefficient goes to Rk[a] (0 for the others) and is taken off
    rn[a]; 0 (projection off a basis vector): every row. A zero coefficient skips the update
    (it would change nothing)."""
    zero = type(J).dtype(0.0)
    for a in range(first, r, stride):
        if a != p:
            cf = zero
            if book == 0 or rn[a] > zero:
                a0 = wp.max(lo[a], ulo)
                a1 = wp.min(hi[a], uhi)
                if a0 < a1:
                    cf = dot_sup(J[a], u, sup, a0, a1)
                    if book != 0:
                        rn[a] = rn[a] - cf * cf
                    if cf != zero:
                        sub_sup(J[a], cf, u, sup, ulo, uhi)
                        lo[a] = wp.min(lo[a], ulo)
                        hi[a] = wp.max(hi[a], uhi)
            if book != 0:
                Rk[a] = cf


@wp.func
def proj_off(y: wp.array(dtype=Any), V: wp.array2d(dtype=Any), a0: int, a1: int,
             sup: wp.array(dtype=wp.int32), k0: int, ns: int):
    """y -= V[a] (V[a] . y) for a = a0..a1-1 in turn (modified Gram-Schmidt against
    orthonormal rows of V) over support entries k0..ns-1; a zero coefficient skips its update."""
    zero = type(y).dtype(0.0)
    for a in range(a0, a1):
        cf = dot_sup(y, V[a], sup, k0, ns)
        if cf != zero:
            sub_sup(y, cf, V[a], sup, k0, ns)


@wp.func
def jacobi_eigvals(G: wp.array2d(dtype=Any), r: int, max_sweeps: int, tol: Any):
    """Cyclic Jacobi: on return diag(G) holds the eigenvalues of the symmetric r x r G
    (eigenvectors are not formed; only the upper triangle is kept up to date). Stops when the
    off-diagonal sum of squares is below ``tol`` times the diagonal's."""
    zero = type(G).dtype(0.0)
    one = type(G).dtype(1.0)
    two = type(G).dtype(2.0)
    tiny = type(G).dtype(1e-30)
    for sweep in range(max_sweeps):
        off = zero
        dia = zero
        for i in range(r):
            dia += G[i, i] * G[i, i]
            for j in range(i + 1, r):
                off += G[i, j] * G[i, j]
        if off <= tol * dia or off < tiny:
            break
        for p in range(r):
            for q in range(p + 1, r):
                apq = G[p, q]
                if wp.abs(apq) > tiny:
                    app = G[p, p]
                    aqq = G[q, q]
                    theta = (aqq - app) / (two * apq)
                    tt = one / (wp.abs(theta) + wp.sqrt(theta * theta + one))
                    if theta < zero:
                        tt = -tt
                    c = one / wp.sqrt(tt * tt + one)
                    s = tt * c
                    for k in range(r):
                        if k != p and k != q:
                            # entries (k, p), (k, q) of the symmetric matrix, held in the upper triangle
                            akp = G[wp.min(k, p), wp.max(k, p)]
                            akq = G[wp.min(k, q), wp.max(k, q)]
                            G[wp.min(k, p), wp.max(k, p)] = c * akp - s * akq
                            G[wp.min(k, q), wp.max(k, q)] = c * akq + s * akp
                    G[p, p] = app - tt * apq
                    G[q, q] = aqq + tt * apq
                    G[p, q] = zero


@wp.func
def cholesky(M: wp.array2d(dtype=Any), Lc: wp.array2d(dtype=Any), k: int, lam2: Any, lane: int, lanes: int):
    """Lower Cholesky factor of M + lam2 I (k x k) into Lc. ``lanes`` > 1: the lanes of a block
    (all calling it) share each column's entries below the diagonal, with a block barrier after
    the diagonal and after the column; every entry is computed as one thread computes it."""
    tiny = type(M).dtype(1e-30)
    if lanes == 1:
        for j in range(k):
            s = M[j, j] + lam2
            for p in range(j):
                s -= Lc[j, p] * Lc[j, p]
            d = wp.sqrt(wp.max(s, tiny))
            Lc[j, j] = d
            for i in range(j + 1, k):
                s2 = M[i, j]
                for p in range(j):
                    s2 -= Lc[i, p] * Lc[j, p]
                Lc[i, j] = s2 / d
    else:
        for j in range(k):
            if lane == 0:
                s = M[j, j] + lam2
                for p in range(j):
                    s -= Lc[j, p] * Lc[j, p]
                Lc[j, j] = wp.sqrt(wp.max(s, tiny))
            block_sync()
            d = Lc[j, j]
            for i in range(j + 1 + lane, k, lanes):
                s2 = M[i, j]
                for p in range(j):
                    s2 -= Lc[i, p] * Lc[j, p]
                Lc[i, j] = s2 / d
            block_sync()


@wp.func
def gram_entry(Rc: wp.array2d(dtype=Any), i: int, j: int, r: int, G: wp.array2d(dtype=Any)):
    s = type(Rc).dtype(0.0)
    for a in range(r):
        s += Rc[i, a] * Rc[j, a]
    G[i, j] = s
    G[j, i] = s


@wp.func
def gram_rhs(Rc: wp.array2d(dtype=Any), k: int, r: int, G: wp.array2d(dtype=Any),
             ea: wp.array(dtype=Any), ep: wp.array(dtype=Any), ya: wp.array(dtype=Any),
             yp: wp.array(dtype=Any), first: int, stride: int):
    """G = R R^T (k x k, R = Rc[:k, :r]) and ya = R ea, yp = R ep: the entries first,
    first + stride, ... (of the k x k square in row-major order, upper triangle, and of ya, yp),
    so that lanes of a block may share them out; each entry is computed as one thread computes
    it."""
    zero = type(Rc).dtype(0.0)
    if stride == 1:
        for i in range(k):
            for j in range(i, k):
                gram_entry(Rc, i, j, r, G)
    else:
        for idx in range(first, k * k, stride):
            i = idx // k
            j = idx - i * k
            if j >= i:
                gram_entry(Rc, i, j, r, G)
    for i in range(first, k, stride):
        sa = zero
        sp = zero
        for a in range(r):
            sa += Rc[i, a] * ea[a]
            sp += Rc[i, a] * ep[a]
        ya[i] = sa
        yp[i] = sp


@wp.func
def cho_solve(Lc: wp.array2d(dtype=Any), k: int, x: wp.array(dtype=Any)):
    """Solve (Lc Lc^T) y = x in place (k entries)."""
    for i in range(k):
        s = x[i]
        for p in range(i):
            s -= Lc[i, p] * x[p]
        x[i] = s / Lc[i, i]
    for ii in range(k):
        i = k - 1 - ii
        s = x[i]
        for p in range(i + 1, k):
            s -= Lc[p, i] * x[p]
        x[i] = s / Lc[i, i]


GENERIC_LOOPS = SimpleNamespace(dot_sup=dot_sup, sub_sup=sub_sup, add2_sup=add2_sup, mgs_rows=mgs_rows, proj_off=proj_off,
                                cholesky=cholesky, cho_solve=cho_solve, gram_rhs=gram_rhs)
"""The loops and solves a native build replaces, in their generic form."""
