"""The tree-sparse factor A = L^T D L of the mass matrix (Featherstone's LTDL, no fill-in for a
parent-before-child numbering), its solve, and the whitening z = D^1/2 L qdd in which the
controller works (the A-metric becomes Euclidean). ``Lt`` is the (n, n) factor of one trial.

Generic over the scalar type; these walk the parent array at run time (the native build
replaces them with code compiled for one skeleton, :mod:`mdcwarp.native`).
"""

# no `from __future__ import annotations`: Warp reads the annotations as types
from typing import Any

import warp as wp

__all__ = ["ltdl_inplace", "ltdl", "ltdl_solve", "whiten_rows3", "whiten_row1", "unwhiten", "whiten", "whitened_force"]


@wp.func
def ltdl_inplace(mdl: Any, Lt: wp.array2d(dtype=Any)):
    """Factor the lower tree entries of A held in Lt into A = L^T D L in place (Featherstone's
    LTDL: no fill-in for a parent-before-child numbering). Returns the smallest pivot."""
    for kk in range(mdl.n):
        k = mdl.n - 1 - kk
        dk = Lt[k, k]
        i = mdl.parent[k]
        while i >= 0:
            a = Lt[k, i] / dk
            j = int(i)
            while j >= 0:
                Lt[i, j] = Lt[i, j] - a * Lt[k, j]
                j = mdl.parent[j]
            Lt[k, i] = a
            i = mdl.parent[i]
    dmin = Lt[0, 0]
    for i in range(mdl.n):
        dmin = wp.min(dmin, Lt[i, i])
    return dmin


@wp.func
def ltdl(mdl: Any, t: int, w: Any):
    """Factor w.A[t] into w.L[t] (copy of the tree entries, then in place). Returns min pivot."""
    for i in range(mdl.n):
        j = int(i)
        while j >= 0:
            w.L[t, i, j] = w.A[t, i, j]
            j = mdl.parent[j]
    return ltdl_inplace(mdl, w.L[t])


@wp.func
def ltdl_solve(mdl: Any, Lt: wp.array2d(dtype=Any), x: wp.array(dtype=Any)):
    """Solve A y = x in place, with Lt the (n, n) factor of one trial."""
    for kk in range(mdl.n):
        k = mdl.n - 1 - kk
        xk = x[k]
        i = mdl.parent[k]
        while i >= 0:
            x[i] = x[i] - Lt[k, i] * xk
            i = mdl.parent[i]
    for k in range(mdl.n):
        x[k] = x[k] / Lt[k, k]
    for k in range(mdl.n):
        s = x[k]
        i = mdl.parent[k]
        while i >= 0:
            s = s - Lt[k, i] * x[i]
            i = mdl.parent[i]
        x[k] = s


@wp.func
def whiten_rows3(mdl: Any, Lt: wp.array2d(dtype=Any), leaf: int, J: wp.array2d(dtype=Any), row: int):
    """Rows row..row+2 of J, non-zero only on the ancestors of link ``leaf``, become
    D^-1/2 L^-T J^T in place (only that ancestor path is touched), so that
    J A^-1 J^T = Jw Jw^T and J qdd = Jw z with z = D^1/2 L qdd."""
    k = int(leaf)
    while k >= 0:
        x0 = J[row, k]
        x1 = J[row + 1, k]
        x2 = J[row + 2, k]
        i = mdl.parent[k]
        while i >= 0:
            lk = Lt[k, i]
            J[row, i] = J[row, i] - lk * x0
            J[row + 1, i] = J[row + 1, i] - lk * x1
            J[row + 2, i] = J[row + 2, i] - lk * x2
            i = mdl.parent[i]
        s = type(Lt).dtype(1.0) / wp.sqrt(Lt[k, k])
        J[row, k] = x0 * s
        J[row + 1, k] = x1 * s
        J[row + 2, k] = x2 * s
        k = mdl.parent[k]


@wp.func
def whiten_row1(mdl: Any, Lt: wp.array2d(dtype=Any), leaf: int, J: wp.array2d(dtype=Any), row: int):
    """Single-row version of whiten_rows3."""
    k = int(leaf)
    while k >= 0:
        x0 = J[row, k]
        i = mdl.parent[k]
        while i >= 0:
            J[row, i] = J[row, i] - Lt[k, i] * x0
            i = mdl.parent[i]
        J[row, k] = x0 / wp.sqrt(Lt[k, k])
        k = mdl.parent[k]


@wp.func
def unwhiten(mdl: Any, Lt: wp.array2d(dtype=Any), z: wp.array(dtype=Any), out: wp.array(dtype=Any)):
    """out = L^-1 D^-1/2 z (joint space from whitened coordinates)."""
    for k in range(mdl.n):
        s = z[k] / wp.sqrt(Lt[k, k])
        i = mdl.parent[k]
        while i >= 0:
            s = s - Lt[k, i] * out[i]
            i = mdl.parent[i]
        out[k] = s


@wp.func
def whiten(mdl: Any, Lt: wp.array2d(dtype=Any), x: wp.array(dtype=Any), out: wp.array(dtype=Any)):
    """out = D^1/2 L x (whitened coordinates of a joint-space vector)."""
    for k in range(mdl.n):
        s = x[k]
        i = mdl.parent[k]
        while i >= 0:
            s = s + Lt[k, i] * x[i]
            i = mdl.parent[i]
        out[k] = s * wp.sqrt(Lt[k, k])


@wp.func
def whitened_force(mdl: Any, Lt: wp.array2d(dtype=Any), z: wp.array(dtype=Any), out: wp.array(dtype=Any)):
    """out += L^T D^1/2 z, i.e. A qdd for qdd = L^-1 D^-1/2 z."""
    for kk in range(mdl.n):
        k = mdl.n - 1 - kk
        y = z[k] * wp.sqrt(Lt[k, k])
        out[k] = out[k] + y
        i = mdl.parent[k]
        while i >= 0:
            out[i] = out[i] + Lt[k, i] * y
            i = mdl.parent[i]
