"""Dense numpy reference of the prioritized controller (test oracle, independent of the kernels)."""

import numpy as np


def prioritized_qdd(A, levels, qdd_posture=None, rcond=1e-10, metric="mass", lever=0.0, kv=0.0, qd=None):
    """Accelerations of the prioritized operational-space controller with full compensation.

    A: (n, n) mass matrix; levels: list of (J_k (r, n), e_k (r,)) with e_k = xdd*_k - Jdot_k qdot,
    highest first; qdd_posture: (n,) posture acceleration projected into the remaining null space,
    A-orthogonally (metric 'mass': N qdd_p) or Euclidean-orthogonally ('joint': (I - pinv(J) J) qdd_p
    with J every level's rows stacked). Returns (qdd, N) with N the dynamically consistent
    null-space projector left after all levels.

    ``lever`` [m/rad] > 0: each level's share v, in the span S of its new directions, solves
    (G + lever^4 G^-1) c = (J B)^T e' - lever^4 G^-1 B^T kv qd for v = B c, B a Euclidean-orthonormal
    basis of S, G = (J B)^T (J B), e' = e - J qdd (ControllerSettings.lever, written from its
    definition: in the basis where G is diagonal, s^4 / (s^4 + lever^4) of the level's own
    solution, the rest toward -kv qd). The projector is the undamped one.
    """
    n = A.shape[0]
    Ainv = np.linalg.inv(A)
    qdd = np.zeros(n)
    N = np.eye(n)
    for J, e in levels:
        Jp = J @ N
        lam_inv = Jp @ Ainv @ Jp.T
        lam = np.linalg.pinv(lam_inv, rcond=rcond, hermitian=True)
        Jbar = Ainv @ Jp.T @ lam
        if lever > 0:
            U, sv, _ = np.linalg.svd(Ainv @ Jp.T, full_matrices=False)
            B = U[:, sv > rcond * sv[0]]
            JB = J @ B
            Gi = np.linalg.inv(JB.T @ JB)
            c = np.linalg.solve(JB.T @ JB + lever ** 4 * Gi, JB.T @ (e - J @ qdd) - lever ** 4 * Gi @ B.T @ (kv * qd))
            qdd = qdd + B @ c
        else:
            qdd = qdd + Jbar @ (e - J @ qdd)
        N = N - Jbar @ Jp
    if qdd_posture is not None:
        if metric == "mass":
            qdd = qdd + N @ qdd_posture
        else:
            Js = np.vstack([J for J, _ in levels])
            qdd = qdd + qdd_posture - np.linalg.pinv(Js, rcond=rcond) @ (Js @ qdd_posture)
    return qdd, N


def onto_markers(dyn, q, markers, x_target, iterations=10, rcond=1e-8):
    """(K, nq) configurations closest to q (K, nq) in the A(q)-metric whose markers sit at x_target (K, m, 3).

    Gauss-Newton with the dynamically consistent inverse, q <- q ⊕ Jbar (x_target - x(q)) (the
    step in velocity coordinates, applied on the manifold); its first step is the linearisation
    Jbar_x Dx_x that the joint-error estimate records.
    """
    model = dyn.models[0]
    q = np.array(q, float)
    xt = np.asarray(x_target).reshape(len(q), -1)
    for _ in range(iterations):
        A = dyn.crba(q)
        J = dyn.marker_jacobians(q, None, markers)[3]
        x = dyn.marker_positions(q, markers).reshape(len(q), -1)
        for k in range(len(q)):
            AiJt = np.linalg.solve(A[k], J[k].T)
            q[k] = model.integrate(q[k], AiJt @ np.linalg.pinv(J[k] @ AiJt, rcond=rcond, hermitian=True) @ (xt[k] - x[k]))
    return q
