"""Every Warp struct of the project, declared once, and the named constants the kernels share.

The structs carry arrays whose element type is the scalar type of a run (``wp.float32`` on a GPU
by default, ``wp.float64`` for tight tests), so they are declared per scalar type:
``structs(scalar)`` builds the set once per type and returns the same classes every time
(arrays allocated for one kernel build work with every other of that type).

Shapes use T trials, n DoFs (links), M markers, V model variants, S task slots, L levels, R task
rows per level at most, D data items, F capture frames, C recorded frames per chunk. Units are
SI: m, s, rad, kg, N; "rad | m" is a joint coordinate (hinge | slide).
"""

# no `from __future__ import annotations`: Warp reads the struct annotations as types
from types import SimpleNamespace

import warp as wp

from ._warp import per_scalar
from .model.skeleton import BALL as _BALL
from .model.skeleton import HINGE as _HINGE
from .model.skeleton import SLIDE as _SLIDE

__all__ = ["structs", "HINGE", "SLIDE", "BALL", "STATUS_OK", "STATUS_DIVERGED", "STATUS_NAMES", "STATUS_RECOVERED", "POSTURE_MASS",
           "POSTURE_JOINT", "POSTURE_METRICS", "KERNEL_CODES"]

HINGE = wp.constant(_HINGE)
"""Joint type: rotation about the link's axis [rad] (``Model.dof_type``)."""
SLIDE = wp.constant(_SLIDE)
"""Joint type: translation along the link's axis [m]."""
BALL = wp.constant(_BALL)
"""Joint type: one of the three DoFs of a ball joint, angular velocity [rad/s] about a segment-frame
axis; the joint's orientation is a unit quaternion (w, x, y, z) in q at ``ModelArrays.qadr``."""

STATUS_OK = wp.constant(0)
"""Trial status: running or finished normally."""
STATUS_DIVERGED = wp.constant(1)
"""Trial status: a NaN or a joint speed above its bound (``Goals.qd_bound``); the step freezes the
trial at its last finite state, and the host re-seats it on the markers (``Reconstruction``)."""
STATUS_NAMES = {STATUS_OK: "ok", STATUS_DIVERGED: "diverged"}
STATUS_RECOVERED = "recovered"
"""Host status of a trial that diverged and was re-seated, and ran to its end."""

POSTURE_MASS = wp.constant(0)
"""Posture null-space metric: A-orthogonal (dynamically consistent) projection only."""
POSTURE_JOINT = wp.constant(1)
"""Posture null-space metric: Euclidean in joint space first, then off the task levels."""
POSTURE_METRICS = {"mass": POSTURE_MASS, "joint": POSTURE_JOINT}

KERNEL_CODES = ("auto", "native", "generic")
"""How the step walks the skeleton (``SimSettings.kernel_code``); 'auto' is 'native'."""


def _structs(scalar):
    vec3 = wp.types.vector(3, scalar)
    mat33 = wp.types.matrix((3, 3), scalar)

    # ------------------------------------------------------------------ dynamics (model, scratch)
    @wp.struct
    class ModelArrays:
        """Model on the device. n links, M markers, V variants (one per distinct scaling)."""

        parent: wp.array(dtype=wp.int32)  # (n,) parent link, -1 = world
        jtype: wp.array(dtype=wp.int32)  # (n,) HINGE / SLIDE / BALL of each link's DoF
        qadr: wp.array(dtype=wp.int32)  # (n,) index in q of the DoF's coordinate (BALL: the quaternion's w)
        jparent: wp.array(dtype=wp.int32)  # (n,) link whose velocity turns the DoF's axis (velocity
        # product): the parent, except for the 2nd and 3rd DoFs of a ball (the ball's parent)
        jsub: wp.array(dtype=wp.int32)  # (n,) place of the DoF in its ball (0, 1, 2; 0 elsewhere)
        axis: wp.array(dtype=vec3)  # (n,) joint axis in the link frame
        pos0: wp.array2d(dtype=vec3)  # (V, n) [m] link origin in the parent frame at q = 0
        mass: wp.array2d(dtype=scalar)  # (V, n) [kg]
        com: wp.array2d(dtype=vec3)  # (V, n) [m] CoM in the link frame
        inertia: wp.array2d(dtype=mat33)  # (V, n) [kg m^2] about the CoM, link frame
        marker_link: wp.array(dtype=wp.int32)  # (M,) -1 = fixed to the world
        marker_offset: wp.array2d(dtype=vec3)  # (V, M) [m] in the link frame
        q_lower: wp.array(dtype=scalar)  # (n,) [rad | m] joint range (clipped to finite values)
        q_upper: wp.array(dtype=scalar)  # (n,) [rad | m]
        keep: wp.array(dtype=wp.int32)  # (n,) 1 where dynamics_terms stores the link's pose and
        # velocities (links with markers, parents other than of the next link), 0 elsewhere
        body: wp.array(dtype=wp.int32)  # (n,) 1 where the link has mass (any variant) or is such a
        # parent: its own spatial force and inertia are stored; 0: massless, they are zero
        ball_dof: wp.array(dtype=wp.int32)  # (nb,) first DoF of each ball joint (the free root's rotation included)
        ball_axes: wp.array(dtype=mat33)  # (nb,) columns: the ball's coordinate axes in order (segment frame),
        # the last turned round where the three are left-handed (see ball_flip)
        ball_flip: wp.array(dtype=scalar)  # (nb,) -1 where the last axis was turned round (its angle with it), else 1
        ball_lower: wp.array(dtype=vec3)  # (nb,) [rad] lower bounds of the ball's coordinates (clipped to finite)
        ball_upper: wp.array(dtype=vec3)  # (nb,) [rad]
        nball: int  # nb (the arrays hold at least one entry)
        gravity: vec3  # [m/s^2], e.g. (0, 0, -9.81)
        n: int  # DoFs (= links: one DoF per link), the length of the velocity state
        nq: int  # length of the position state (each ball joint holds 4 numbers for its 3 DoFs)
        nmarkers: int  # M

    @wp.struct
    class Work:
        """Per-trial scratch of the dynamics (layout chosen by the host: trial-major on CPU)."""

        R: wp.array2d(dtype=mat33)  # (T, n) link orientation (world)
        p: wp.array2d(dtype=vec3)  # (T, n) [m] link origin (world)
        sw: wp.array2d(dtype=vec3)  # (T, n) motion subspace, angular
        sv: wp.array2d(dtype=vec3)  # (T, n) motion subspace, linear
        vw: wp.array2d(dtype=vec3)  # (T, n) spatial velocity, angular [rad/s]
        vv: wp.array2d(dtype=vec3)  # (T, n) spatial velocity, linear [m/s]
        aw: wp.array2d(dtype=vec3)  # (T, n) spatial bias acceleration (qdd = 0, with gravity)
        av: wp.array2d(dtype=vec3)  # (T, n)
        fw: wp.array2d(dtype=vec3)  # (T, n) spatial force, moment [N m]
        fv: wp.array2d(dtype=vec3)  # (T, n) spatial force, force [N]
        h: wp.array2d(dtype=vec3)  # (T, n) [kg m] first moment m c of each link (world)
        Io: wp.array2d(dtype=mat33)  # (T, n) [kg m^2] rotational inertia about the world origin
        cm: wp.array2d(dtype=scalar)  # (T, n) composite mass
        ch: wp.array2d(dtype=vec3)  # (T, n) composite first moment
        cI: wp.array2d(dtype=mat33)  # (T, n) composite rotational inertia about the origin
        A: wp.array3d(dtype=scalar)  # (T, n, n) joint-space mass matrix
        L: wp.array3d(dtype=scalar)  # (T, n, n) its L^T D L factor (tree-sparse, in place)
        bias: wp.array2d(dtype=scalar)  # (T, n) b + g [N m or N]

    # ------------------------------------------------------------------ controller (tasks, scratch)
    @wp.struct
    class Tasks:
        """Marker tasks and gains, per trial (T trials, S slots, L levels, n DoFs)."""

        slot_marker: wp.array2d(dtype=wp.int32)  # (T, S) model marker of each slot, slots grouped by level
        level_start: wp.array2d(dtype=wp.int32)  # (T, L + 1) first slot of each level
        n_levels: wp.array(dtype=wp.int32)  # (T,)
        kp: wp.array2d(dtype=scalar)  # (T, L) [1/s^2]
        kv: wp.array2d(dtype=scalar)  # (T, L) [1/s]
        post_kp: wp.array(dtype=scalar)  # (T,) [1/s^2] posture stiffness (mass-weighted)
        post_kv: wp.array(dtype=scalar)  # (T,) [1/s] posture damping
        post_mask: wp.array(dtype=scalar)  # (n,) 1: pulled to the nominal posture, 0: only damped
        q_nominal: wp.array2d(dtype=scalar)  # (T or 1, nq) nominal posture
        vmax: scalar  # [m/s] saturation of the position-error velocity (Kp/Kv) e
        sr_eps: scalar  # [1] rank cut-off, relative to the level's largest raw Lambda^-1 diagonal
        sr_damp: scalar  # [1] largest damping lambda of the task-space inverse, lambda^2 relative to the same diagonal
        sr_threshold: scalar  # [1] relative singular value below which a level is damped
        post_metric: int  # posture null-space metric: POSTURE_JOINT or POSTURE_MASS
        jl_on: int  # joint-limit task at the top of the hierarchy
        jl_margin: scalar  # [rad] activation margin inside the limits
        jl_kp: scalar  # [1/s^2]
        jl_kv: scalar  # [1/s]

    @wp.struct
    class CWork:
        """Controller scratch (R rows per level at most, n DoFs), whitened coordinates."""

        Jr: wp.array3d(dtype=scalar)  # (T, R, n) whitened rows of the level, projected in place
        U: wp.array3d(dtype=scalar)  # (T, n, n) orthonormal basis of the higher levels (whitened)
        lev_start: wp.array2d(dtype=wp.int32)  # (T, n + 1) first basis vector of the level of each basis vector
        Minv: wp.array3d(dtype=scalar)  # (T, n, n) block-diagonal (R R^T)^-1 of each level (recorded frames)
        Rc: wp.array3d(dtype=scalar)  # (T, R, R) coefficients of the level's rows on its new basis vectors
        rn: wp.array2d(dtype=scalar)  # (T, R) residual norms^2 of the rows during pivoting
        G: wp.array3d(dtype=scalar)  # (T, R, R) R R^T (kept part of Lambda^-1 of the level)
        E: wp.array3d(dtype=scalar)  # (T, R, R) its Cholesky factor / eigenvalue workspace
        V: wp.array3d(dtype=scalar)  # (T, R, R) damped factor / eigenvectors
        ya: wp.array2d(dtype=scalar)  # (T, R) least-squares right-hand side / solution (accelerations)
        yp: wp.array2d(dtype=scalar)  # (T, R) same for the position errors
        eacc: wp.array2d(dtype=scalar)  # (T, R) xdd* - Jdot qdot - J qdd
        epos: wp.array2d(dtype=scalar)  # (T, R) marker error not explained by higher levels [m]
        z: wp.array2d(dtype=scalar)  # (T, n) whitened commanded acceleration
        zq: wp.array2d(dtype=scalar)  # (T, n) whitened joint-error estimate
        qdd: wp.array2d(dtype=scalar)  # (T, n) commanded acceleration (joint space)
        dq: wp.array2d(dtype=scalar)  # (T, n) joint-error estimate Jbar_x Dx_x (joint space)
        torque: wp.array2d(dtype=scalar)  # (T, n) [N m | N] commanded joint torque (passed to the integration)
        post_acc: wp.array2d(dtype=scalar)  # (T, n) posture acceleration (joint space), scratch of posture()
        post_acc_w: wp.array2d(dtype=scalar)  # (T, n) the same whitened, scratch of posture()
        Bw: wp.array3d(dtype=scalar)  # (T, R, n) unwhitened basis vectors of one level (recorded frames)
        Vq: wp.array3d(dtype=scalar)  # (T, n, n) orthonormal joint-space basis of the task rows (posture)
        nv: wp.array(dtype=wp.int32)  # (T,) its size; -1 until first built
        range_on: wp.array2d(dtype=wp.int32)  # (T, n) range row of each coordinate this step: 0 none, 1 lower, 2 upper bound
        range_solve: wp.array(dtype=wp.int32)  # (T,) this step's solves with range rows so far; -1 once the step needs no more
        sup: wp.array2d(dtype=wp.int32)  # (T, n) DoFs that move some controlled marker this step (support)
        insup: wp.array2d(dtype=wp.int32)  # (T, n) 1 + its position in sup where a DoF is in the support, else 0
        rlo: wp.array2d(dtype=wp.int32)  # (T, R) a row is zero outside support positions rlo..rhi-1
        rhi: wp.array2d(dtype=wp.int32)  # (T, R)
        ulo: wp.array2d(dtype=wp.int32)  # (T, n) the same range for each basis vector
        uhi: wp.array2d(dtype=wp.int32)  # (T, n)
        nsup: wp.array(dtype=wp.int32)  # (T,) support size
        nsat: wp.array(dtype=wp.int32)  # (T,) the first nsat support DoFs are saturated: U[:nsat] spans them exactly
        nb: wp.array(dtype=wp.int32)  # (T,) basis size (rank taken by the tasks)
        nr: wp.array(dtype=wp.int32)  # (T,) rows of the range level (lane 0 builds them, the block's lanes read the count)
        err2: wp.array2d(dtype=scalar)  # (T, R) squared error [m^2] of each marker of the level being built
        dx2: wp.array(dtype=scalar)  # (T,) ||Dx_x||^2 [m^2]

    # ------------------------------------------------------------------ step (goals, state, record)
    @wp.struct
    class Goals:
        """Desired marker trajectories as cubic pieces between capture frames (D data items)."""

        coef: wp.array4d(dtype=vec3)  # (D, F - 1, M, 4) coefficients c0..c3 of c0 + c1 s + c2 s^2 + c3 s^3, s [s]
        valid: wp.array3d(dtype=wp.uint8)  # (D, F, M) 1 where the sample exists (after gap filling)
        nframes: wp.array(dtype=wp.int32)  # (D,)
        rate: wp.array(dtype=scalar)  # (D,) [Hz]
        data_id: wp.array(dtype=wp.int32)  # (T,) data item of each trial
        qd_bound: wp.array2d(dtype=scalar)  # (D, n) [rad/s | m/s] joint speed beyond which a trial has diverged
        amax: wp.array(dtype=scalar)  # (D,) [m/s^2] bound of each marker's commanded acceleration
        lever: wp.array(dtype=scalar)  # (D,) [m/rad] directions moving the markers less than this per radian are damped

    @wp.struct
    class State:
        """Simulated state of every trial."""

        q: wp.array2d(dtype=scalar)  # (T, nq) [rad | m | 1] position state (quaternions w, x, y, z)
        qd: wp.array2d(dtype=scalar)  # (T, n) [rad/s | m/s] velocity state (ball: segment-frame angular velocity)
        step: wp.array(dtype=wp.int32)  # (T,) control steps taken (settle phase included)
        status: wp.array(dtype=wp.int32)  # (T,) STATUS_OK / STATUS_DIVERGED
        stop: wp.array(dtype=wp.int32)  # (T,) a trial waits at this step (the end of the chunk being run)
        trip: wp.array(dtype=wp.int32)  # (T,) DoF whose speed tripped the divergence test (-1: none)
        model_id: wp.array(dtype=wp.int32)  # (T,) model variant of each trial

    @wp.struct
    class Record:
        """Ring of C recorded frames (slot = frame % C), trial first."""

        q: wp.array3d(dtype=scalar)  # (T, C, nq) [rad | m | 1]
        qd: wp.array3d(dtype=scalar)  # (T, C, n) [rad/s | m/s]
        torque: wp.array3d(dtype=scalar)  # (T, C, n) [N m | N]
        dq: wp.array3d(dtype=scalar)  # (T, C, n) [rad | m] joint-error estimate Jbar_x Dx_x
        x: wp.array3d(dtype=vec3)  # (T, C, M) tracked marker positions [m]
        goal: wp.array3d(dtype=vec3)  # (T, C, M) desired marker positions [m] (NaN where missing)
        level_err: wp.array3d(dtype=scalar)  # (T, C, L) RMS marker error per level [m]
        cond: wp.array3d(dtype=scalar)  # (T, C, L) condition number of Lambda^-1 per level
        bound: wp.array2d(dtype=scalar)  # (T, C) [rad | m] ||Jbar_x|| ||Dx_x||
        rank: wp.array2d(dtype=wp.int32)  # (T, C) task rank taken by the marker levels
        chunk: int  # C

    @wp.struct
    class Params:
        """Stepping parameters shared by every trial."""

        dt: scalar  # [s] control step
        spf: int  # control steps per capture frame
        settle_steps: int  # control steps before time 0 (goals held at the first frame)

    # ------------------------------------------------------------------ inverse-kinematics baseline
    @wp.struct
    class IKWork:
        """Scratch of the per-frame inverse-kinematics baseline."""

        H: wp.array3d(dtype=scalar)  # (T, n, n) normal matrix
        Lc: wp.array3d(dtype=scalar)  # (T, n, n) its Cholesky factor
        g: wp.array2d(dtype=scalar)  # (T, n) gradient / step
        qprev: wp.array2d(dtype=scalar)  # (T, nq) [rad | m | 1] solution of the previous frame
        qd0: wp.array2d(dtype=scalar)  # (T, n) zero velocities for the kinematics

    return SimpleNamespace(scalar=scalar, vec3=vec3, mat33=mat33, ModelArrays=ModelArrays, Work=Work, Tasks=Tasks,
                           CWork=CWork, Goals=Goals, State=State, Record=Record, Params=Params, IKWork=IKWork)


structs = per_scalar(_structs)
