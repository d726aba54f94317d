"""The native code (tree solves compiled for one skeleton, unrolled controller loops), snippet by
snippet, against the generic Warp functions and a dense numpy reference, on small trees of odd
shapes (a chain, a star, a branching tree, a forest of two roots), float32 and float64, on every
available device (CUDA compiles the ``__CUDA_ARCH__`` branch of the staged solves)."""

# no `from __future__ import annotations`: Warp reads the test kernels' annotations as types
import functools

import numpy as np
import pytest
import warp as wp

from conftest import devices
from mdcwarp import native as native_code
from mdcwarp.control.linalg import GENERIC_LOOPS
from mdcwarp.dynamics import kernels as DK
from mdcwarp.types import structs

TREES = {
    "chain": (-1, 0, 1, 2, 3, 4, 5),
    "star": (-1, 0, 0, 0, 0, 0),
    "branching": (-1, 0, 1, 2, 1, 4, 0, 6, 7, 7),
    "forest": (-1, 0, 1, -1, 3, 3),
}
MARKER_LINKS = {"chain": (6, 3), "star": (2, 5), "branching": (3, 5, 8, 9), "forest": (2, 4, 5)}
R = 7  # task rows of the loop tests (odd: the unrolled loops end on a masked chunk)
T = 3  # trials per launch (one random problem each)


def _ancestors(parent, k):
    out, i = [], parent[k]
    while i >= 0:
        out.append(i)
        i = parent[i]
    return out


@functools.cache
def _tree_kernel(scalar, parent, marker_links):
    """A kernel running every tree function of the generic (``parent`` None) or the native build."""
    D = DK.get(scalar) if parent is None else DK.get_tree(scalar, parent, marker_links)
    S = structs(scalar)
    vec3 = S.vec3

    @wp.kernel(enable_backward=False, module="unique")
    def tree_kernel(mdl: S.ModelArrays, w: S.Work, Lt: wp.array3d(dtype=scalar), x: wp.array2d(dtype=scalar),
                    z: wp.array2d(dtype=scalar), zq: wp.array2d(dtype=scalar), pt: wp.array2d(dtype=vec3),
                    dmin: wp.array(dtype=scalar), solve: wp.array2d(dtype=scalar), wh: wp.array2d(dtype=scalar),
                    unwh: wp.array2d(dtype=scalar), force: wp.array2d(dtype=scalar), J: wp.array3d(dtype=scalar),
                    dz: wp.array2d(dtype=scalar), dzq: wp.array2d(dtype=scalar), nrm: wp.array2d(dtype=scalar)):
        t = wp.tid()
        dmin[t] = D.ltdl_inplace(mdl, Lt[t])
        for i in range(mdl.n):
            solve[t, i] = x[t, i]
        D.ltdl_solve(mdl, Lt[t], solve[t])
        D.whiten(mdl, Lt[t], x[t], wh[t])
        D.unwhiten(mdl, Lt[t], z[t], unwh[t])
        for i in range(mdl.n):
            force[t, i] = x[t, i]
        D.whitened_force(mdl, Lt[t], z[t], force[t])
        for m in range(mdl.nmarkers):
            D.marker_rows(mdl, t, m, pt[t, m], w, Lt[t], J[t], 3 * m, z[t], zq[t], dz[t], dzq[t], nrm[t])

    return tree_kernel


def _tree_problem(parent, marker_links, dtype, rng):
    """Random tree-sparse A = L^T D L (unit L on the ancestor entries), its lower tree entries as
    the factor's input, vectors, and motion subspaces / marker points for the marker rows (one
    marker on each link of ``marker_links`` and one on a link outside them: the generic fallback)."""
    n = len(parent)
    Lf = np.zeros((T, n, n))
    for k in range(n):
        Lf[:, k, k] = 1.0
        for i in _ancestors(parent, k):
            Lf[:, k, i] = rng.uniform(-0.8, 0.8, T)
    d = rng.uniform(0.5, 2.0, (T, n))
    A = np.einsum("tki,tk,tkj->tij", Lf, d, Lf)
    Lt = np.zeros((T, n, n))
    for k in range(n):
        for i in [k] + _ancestors(parent, k):
            Lt[:, k, i] = A[:, k, i]
    outside = [k for k in range(n) if k not in marker_links]
    links = list(marker_links) + outside[:1]
    return dict(n=n, A=A, Lf=Lf, d=d, Lt=Lt.astype(dtype), links=links,
                x=rng.normal(size=(T, n)).astype(dtype), z=rng.normal(size=(T, n)).astype(dtype),
                zq=rng.normal(size=(T, n)).astype(dtype), sw=rng.normal(size=(T, n, 3)).astype(dtype),
                sv=rng.normal(size=(T, n, 3)).astype(dtype), pt=rng.normal(size=(T, len(links), 3)).astype(dtype))


def _run_tree(scalar, parent, marker_links, native, P, device):
    S = structs(scalar)
    n, M = P["n"], len(P["links"])
    mdl = S.ModelArrays()
    mdl.parent = wp.array(np.array(parent, np.int32), dtype=wp.int32, device=device)
    mdl.marker_link = wp.array(np.array(P["links"], np.int32), dtype=wp.int32, device=device)
    mdl.n, mdl.nmarkers = n, M
    w = S.Work()
    w.sw = wp.array(P["sw"], dtype=S.vec3, device=device)
    w.sv = wp.array(P["sv"], dtype=S.vec3, device=device)

    def arr(a, dtype=scalar):
        return wp.array(np.ascontiguousarray(a), dtype=dtype, device=device)

    Lt = arr(P["Lt"])
    out = {k: wp.zeros((T, n), dtype=scalar, device=device) for k in ("solve", "wh", "unwh", "force")}
    J = wp.zeros((T, 3 * M, n), dtype=scalar, device=device)
    rows = {k: wp.zeros((T, 3 * M), dtype=scalar, device=device) for k in ("dz", "dzq", "nrm")}
    dmin = wp.zeros(T, dtype=scalar, device=device)
    kern = _tree_kernel(scalar, parent if native else None, marker_links if native else None)
    wp.launch(kern, dim=T, device=device,
              inputs=[mdl, w, Lt, arr(P["x"]), arr(P["z"]), arr(P["zq"]), arr(P["pt"], S.vec3), dmin, out["solve"],
                      out["wh"], out["unwh"], out["force"], J, rows["dz"], rows["dzq"], rows["nrm"]])
    res = {k: v.numpy().astype(np.float64) for k, v in {**out, **rows}.items()}
    res.update(Lt=Lt.numpy().astype(np.float64), J=J.numpy().astype(np.float64), dmin=dmin.numpy().astype(np.float64))
    assert all(np.isfinite(v).all() for v in res.values()), "a native or generic output was not written"
    return res


def _tree_reference(parent, P):
    """Dense numpy values of every tree function (float64)."""
    n = P["n"]
    Lf, d = P["Lf"], P["d"]
    x, z, zq = (P[k].astype(np.float64) for k in ("x", "z", "zq"))
    Lt = np.zeros((T, n, n))
    for k in range(n):
        Lt[:, k, k] = d[:, k]
        for i in _ancestors(parent, k):
            Lt[:, k, i] = Lf[:, k, i]
    sq = np.sqrt(d)
    B = np.linalg.inv(Lf) / sq[:, None, :]  # L^-1 D^-1/2 (columns scaled)
    ref = dict(Lt=Lt, dmin=d.min(axis=1), solve=np.linalg.solve(P["A"], x[..., None])[..., 0],
               wh=sq * np.einsum("tij,tj->ti", Lf, x), unwh=np.einsum("tij,tj->ti", B, z),
               force=x + np.einsum("tji,tj->ti", Lf, sq * z))
    M = len(P["links"])
    J = np.zeros((T, 3 * M, n))
    for m, leaf in enumerate(P["links"]):
        for j in [leaf] + _ancestors(parent, leaf):
            col = P["sv"][:, j].astype(np.float64) + np.cross(P["sw"][:, j].astype(np.float64),
                                                              P["pt"][:, m].astype(np.float64))
            J[:, 3 * m: 3 * m + 3, j] = col
    Jw = np.einsum("trj,tjk->trk", J, B)  # rows of J L^-1 D^-1/2
    ref.update(J=Jw, dz=np.einsum("trk,tk->tr", Jw, z), dzq=np.einsum("trk,tk->tr", Jw, zq), nrm=(Jw * Jw).sum(-1))
    return ref


CASES = [(name, "float64", dev) for name in TREES for dev in devices()] + \
        [(name, "float32", dev) for name in ("branching", "forest") for dev in devices()]


@pytest.mark.parametrize("tree,dtype,device", CASES)
def test_tree_functions_native_against_generic_and_dense(tree, dtype, device):
    """Factor (and its smallest pivot), solve, whitening both ways, whitened force and the marker
    rows (including a marker on a link outside the native cases, which takes the generic
    fallback): native equals generic to rounding, and both equal the dense reference."""
    scalar = wp.float64 if dtype == "float64" else wp.float32
    parent, marker_links = TREES[tree], MARKER_LINKS[tree]
    P = _tree_problem(parent, marker_links, np.float64 if dtype == "float64" else np.float32, np.random.default_rng(7))
    assert DK.get_tree(scalar, parent, marker_links).ltdl_solve is not DK.get(scalar).ltdl_solve  # two codes compared
    gen = _run_tree(scalar, parent, marker_links, False, P, device)
    nat = _run_tree(scalar, parent, marker_links, True, P, device)
    ref = _tree_reference(parent, P)
    tol = 1e-10 if dtype == "float64" else 2e-4
    for k, r in ref.items():
        scale = max(1.0, np.abs(r).max())
        assert np.abs(gen[k] - r).max() <= tol * scale, (k, "generic vs dense", np.abs(gen[k] - r).max())
        assert np.abs(nat[k] - r).max() <= tol * scale, (k, "native vs dense", np.abs(nat[k] - r).max())
        assert np.abs(nat[k] - gen[k]).max() <= tol * scale, (k, "native vs generic")


@functools.cache
def _loop_kernel(scalar, native):
    """A kernel running every controller loop of the generic or the native build."""
    C = native_code.loop_funcs(scalar) if native else GENERIC_LOOPS

    @wp.kernel(enable_backward=False, module="unique")
    def loop_kernel(a: wp.array2d(dtype=scalar), b: wp.array2d(dtype=scalar), sup: wp.array2d(dtype=wp.int32),
                    k0: int, ns: int, cf: scalar, y1: wp.array2d(dtype=scalar), y2: wp.array2d(dtype=scalar),
                    dot_out: wp.array(dtype=scalar), Jr: wp.array3d(dtype=scalar), rn: wp.array2d(dtype=scalar),
                    Rk: wp.array2d(dtype=scalar), lo: wp.array2d(dtype=wp.int32), hi: wp.array2d(dtype=wp.int32),
                    r: int, p: int, ulo: int, uhi: int, book: int, V: wp.array3d(dtype=scalar), a0: int, a1: int,
                    py: wp.array2d(dtype=scalar), G: wp.array3d(dtype=scalar), Lc: wp.array3d(dtype=scalar), k: int,
                    lam2: scalar, xs: wp.array2d(dtype=scalar), Rc: wp.array3d(dtype=scalar), Gout: wp.array3d(dtype=scalar),
                    ea: wp.array2d(dtype=scalar), ep: wp.array2d(dtype=scalar), ya: wp.array2d(dtype=scalar),
                    yp: wp.array2d(dtype=scalar)):
        t = wp.tid()
        dot_out[t] = C.dot_sup(a[t], b[t], sup[t], k0, ns)
        C.sub_sup(y1[t], cf, a[t], sup[t], k0, ns)
        C.add2_sup(y2[t], cf, b[t], -cf, a[t], sup[t], k0, ns)
        C.mgs_rows(Jr[t], r, p, rn[t], Rk[t], b[t], sup[t], ulo, uhi, lo[t], hi[t], book, 0, 1)
        C.proj_off(py[t], V[t], a0, a1, sup[t], k0, ns)
        C.cholesky(G[t], Lc[t], k, lam2, 0, 1)
        C.cho_solve(Lc[t], k, xs[t])
        C.gram_rhs(Rc[t], k, r, Gout[t], ea[t], ep[t], ya[t], yp[t], 0, 1)

    return loop_kernel


def _loop_problem(n, rng):
    sup = np.stack([rng.permutation(n) for _ in range(T)]).astype(np.int32)
    ns = n - 1  # the last support entry stays out
    Q = np.linalg.qr(rng.normal(size=(T, n, n)))[0].transpose(0, 2, 1)  # orthonormal rows
    Jr = rng.normal(size=(T, R, n))
    X = rng.normal(size=(T, R + 2, R))
    return dict(sup=sup, ns=ns, a=rng.normal(size=(T, n)), b=Q[:, 0] * 1.0, y1=rng.normal(size=(T, n)),
                y2=rng.normal(size=(T, n)), Jr=Jr, rn=(Jr * Jr).sum(-1), Vraw=rng.normal(size=(T, R, n)),
                py=rng.normal(size=(T, n)),
                G=np.einsum("tai,taj->tij", X, X)[:, :R, :R], xs=rng.normal(size=(T, R)), Rc=rng.normal(size=(T, R, R)),
                ea=rng.normal(size=(T, R)), ep=rng.normal(size=(T, R)))


def _support_basis(P, k0):
    """(T, R, n) rows orthonormal over the support entries k0..ns-1 and zero elsewhere, as the
    controller's basis vectors are (proj_off's precondition)."""
    n, ns = P["a"].shape[1], P["ns"]
    V = np.zeros((T, R, n))
    for t in range(T):
        idx = P["sup"][t, k0:ns]
        Q = np.linalg.qr(P["Vraw"][t, :, : len(idx)].T)[0].T  # (min(R, len), len)
        V[t, : Q.shape[0]][:, idx] = Q
    return V


def _run_loops(scalar, native, P, device, k0, r, p, book, k, lam2):
    nd = np.float64 if scalar == wp.float64 else np.float32

    def arr(key_or_val, dtype=scalar):
        v = P[key_or_val] if isinstance(key_or_val, str) else key_or_val
        return wp.array(np.ascontiguousarray(v).astype(nd if dtype is scalar else np.int32), dtype=dtype, device=device)

    outs = dict(y1=arr("y1"), y2=arr("y2"), Jr=arr("Jr"), rn=arr("rn"), py=arr("py"), xs=arr("xs"),
                dot=wp.zeros(T, dtype=scalar, device=device), Rk=wp.zeros((T, R), dtype=scalar, device=device),
                lo=arr(np.zeros((T, R)), wp.int32), hi=arr(np.full((T, R), P["ns"]), wp.int32),
                Lc=wp.zeros((T, R, R), dtype=scalar, device=device), Gout=wp.zeros((T, R, R), dtype=scalar, device=device),
                ya=wp.zeros((T, R), dtype=scalar, device=device), yp=wp.zeros((T, R), dtype=scalar, device=device))
    wp.launch(_loop_kernel(scalar, native), dim=T, device=device,
              inputs=[arr("a"), arr("b"), arr("sup", wp.int32), k0, P["ns"], scalar(0.37), outs["y1"], outs["y2"],
                      outs["dot"], outs["Jr"], outs["rn"], outs["Rk"], outs["lo"], outs["hi"], r, p, 0, P["ns"], book,
                      arr(_support_basis(P, k0)), 1, 5, outs["py"], arr("G"), outs["Lc"], k, scalar(lam2), outs["xs"], arr("Rc"),
                      outs["Gout"], arr("ea"), arr("ep"), outs["ya"], outs["yp"]])
    return {key: v.numpy().astype(np.float64) for key, v in outs.items()}


@pytest.mark.parametrize("device", devices())
@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("k0,r,p,book,k,lam2", [(0, R, -1, 0, R, 0.0), (2, 5, 1, 1, 5, 0.3), (1, 1, -1, 1, 1, 0.0),
                                                (3, 6, 4, 1, 3, 0.05)])
def test_controller_loops_native_against_generic(device, dtype, k0, r, p, book, k, lam2):
    """Support dot product and updates, a Gram-Schmidt step over the rows (projection and
    pivoting bookkeeping), modified Gram-Schmidt off a basis, Cholesky with damping, its solve and
    the small Gram products: the native (unrolled by four, masked last chunk) loops equal the
    generic ones to rounding, for support offsets and row counts that are not multiples of four.
    Independent checks: the Cholesky factor reproduces G + lam2 I, the solve inverts it."""
    scalar = wp.float64 if dtype == "float64" else wp.float32
    P = _loop_problem(11, np.random.default_rng(3))
    assert native_code.loop_funcs(scalar).dot_sup is not GENERIC_LOOPS.dot_sup  # two codes compared
    gen = _run_loops(scalar, False, P, device, k0, r, p, book, k, lam2)
    nat = _run_loops(scalar, True, P, device, k0, r, p, book, k, lam2)
    tol = 1e-10 if dtype == "float64" else 5e-4
    for key in gen:
        scale = max(1.0, np.abs(gen[key]).max())
        assert np.abs(nat[key] - gen[key]).max() <= tol * scale, (key, np.abs(nat[key] - gen[key]).max())
    Lc = np.tril(gen["Lc"][:, :k, :k])
    G = P["G"][:, :k, :k] + lam2 * np.eye(k)
    assert np.abs(Lc @ Lc.transpose(0, 2, 1) - G).max() <= tol * max(1.0, np.abs(G).max())
    x0 = P["xs"][:, :k]
    assert np.abs(np.einsum("tij,tj->ti", G, gen["xs"][:, :k]) - x0).max() <= 10 * tol * max(1.0, np.abs(x0).max())
    sup, ns = P["sup"], P["ns"]
    dot_ref = np.array([sum(P["a"][t, sup[t, q]] * P["b"][t, sup[t, q]] for q in range(k0, ns)) for t in range(T)])
    assert np.abs(gen["dot"] - dot_ref).max() <= tol * max(1.0, np.abs(dot_ref).max())
