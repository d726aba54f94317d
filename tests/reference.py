"""Dense numpy reference of the prioritized controller (test oracle, independent of the kernels)."""

import numpy as np


def prioritized_qdd(A, levels, qdd_posture=None, rcond=1e-10):
    """Accelerations of the prioritized operational-space controller with full compensation.

    A: (n, n) mass matrix; levels: list of (J_k (r, n), e_k (r,)) with e_k = xdd*_k - Jdot_k qdot,
    highest first; qdd_posture: (n,) posture acceleration projected into the remaining null space.
    Returns (qdd, N) with N the null-space projector left after all levels.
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
        qdd = qdd + Jbar @ (e - J @ qdd)
        N = N - Jbar @ Jp
    if qdd_posture is not None:
        qdd = qdd + N @ qdd_posture
    return qdd, N
