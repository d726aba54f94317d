"""Batched articulated dynamics in Warp: kinematics, marker Jacobians, CRBA, RNEA, LTDL, integration.

Conventions (Featherstone's spatial algebra in world coordinates about the world origin):

- a motion vector is a pair (w, v): angular part w and linear velocity v of the body-fixed point
  that is at the world origin; a force is (n, f): moment about the origin and force.
- link ``i`` has motion subspace ``S_i = (z_i, o_i x z_i)`` (hinge about world axis z_i through
  point o_i) or ``(0, z_i)`` (slide). A point x on link i moves with ``v_x = Sv + Sw x x``.
- composite inertias are plain sums in this frame, so CRBA needs no frame transforms.
- gravity enters RNEA as a base acceleration ``a_0 = (0, -g)``.

Every function works on one trial ``t`` (one thread per trial), so a kernel that chains them does
the whole step for a trial without synchronisation. Shapes use T trials, n DoFs (links), M
markers, V model variants (``model_id[t]`` picks one).
"""

from .batch import TRIAL_PAD, Dynamics, alloc, upload_models
from .kernels import get as get_kernels

__all__ = ["Dynamics", "alloc", "upload_models", "get_kernels", "TRIAL_PAD"]
