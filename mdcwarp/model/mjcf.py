"""Export a :class:`~mdcwarp.model.human.Model` as MJCF, so MuJoCo can load (and view) it.

The export maps one segment to one MuJoCo body carrying its joints in order (hinges and slides
as such, a ball joint as MuJoCo's ``ball``, the floating root as MuJoCo's ``freejoint``), the
segment's inertial, capsule geoms for viewing (massless, no contacts) and one site per marker.
MuJoCo's ``qpos`` and ``qvel`` then have the same order and meaning as the model's ``q`` and
``qd`` (quaternions w, x, y, z; a ball's velocity in the segment frame; the free joint's linear
velocity in the world frame).

Joint ranges are written for reference but not enforced (``limited="false"``) unless
``limits=True``: the project's dynamics have no limit forces, and MuJoCo's would make the two
simulations part as soon as a range is reached. Ball joints carry no range (MuJoCo's is a cone,
the model's ranges are per coordinate).
"""

from __future__ import annotations

import numpy as np

from .human import Model
from .skeleton import BALL, SLIDE

__all__ = ["to_mjcf"]


def _v(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(x))


def to_mjcf(model: Model, gravity: float = 9.81, timestep: float = 0.001, limits: bool = False) -> str:
    """Return the MJCF XML text of ``model`` (SI units, z up, gravity ``gravity`` [m/s^2]);
    ``limits``: let MuJoCo enforce the joint ranges (off: written with ``limited="false"``)."""
    n = model.n
    seg_dofs: dict[int, list[int]] = {}
    for i in range(n):
        seg_dofs.setdefault(int(model.dof_segment[i]), []).append(i)
    children: dict[int, list[int]] = {}
    for si, p in enumerate(model.segment_parent):
        children.setdefault(int(p), []).append(si)
    seg_markers: dict[int, list[int]] = {}
    link_to_seg = {int(model.segment_link[s]): s for s in range(len(model.segment_names))}
    base_seg = next(s for s, p in enumerate(model.segment_parent) if p < 0)
    for mi, link in enumerate(model.marker_link):
        seg_markers.setdefault(base_seg if link < 0 else link_to_seg[int(link)], []).append(mi)
    base = np.array([0.0, 0.0, model.root_height])
    lines = [
        f'<mujoco model="mdcwarp_human_{model.stature:.3f}m_{model.body_mass:.1f}kg">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option gravity="0 0 {-gravity:.17g}" timestep="{timestep:.17g}" integrator="Euler">',
        '    <flag contact="disable"/>',
        "  </option>",
        '  <default><geom contype="0" conaffinity="0" rgba="0.7 0.7 0.8 1"/><site size="0.012" rgba="1 0.3 0.2 1"/></default>',
        "  <worldbody>",
        '    <light pos="0 -3 4" dir="0 0.6 -0.8"/>',
        '    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.9 0.9 0.9 1"/>',
    ]

    def body(si: int, depth: int):
        pad = "  " * depth
        dofs = seg_dofs.get(si, [])
        if si == base_seg:
            pos = base
        else:
            parent_seg = int(model.segment_parent[si])
            pos = model.dof_pos[dofs[0]].copy()
            if model.segment_link[parent_seg] < 0:
                pos = pos - base  # the fixed base body sits at `base`
        lines.append(f'{pad}<body name="{model.segment_names[si]}" pos="{_v(pos)}">')
        limited = "true" if limits else "false"
        balls = {int(d): b for b, d in enumerate(model.ball_dof)}
        if si == base_seg and model.root == "floating":
            lines.append(f'{pad}  <freejoint name="root"/>')
        for i in dofs:
            if si == base_seg and model.root == "floating":
                continue
            if model.dof_type[i] == BALL:
                if i in balls:  # no range: MuJoCo's ball range is a cone, the model's are per coordinate
                    lines.append(f'{pad}  <joint name="{model.ball_names[balls[i]]}" type="ball"/>')
                continue
            kind = "slide" if model.dof_type[i] == SLIDE else "hinge"
            rng = ""
            if np.isfinite(model.q_lower[i]) and np.isfinite(model.q_upper[i]):
                rng = f' range="{model.q_lower[i]:.17g} {model.q_upper[i]:.17g}" limited="{limited}"'
            lines.append(f'{pad}  <joint name="{model.dof_names[i]}" type="{kind}" axis="{_v(model.dof_axis[i])}"{rng}/>')
        link = int(model.segment_link[si])
        if link >= 0:
            m = model.link_mass[link]
            I = model.link_inertia[link]
            full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
            lines.append(f'{pad}  <inertial pos="{_v(model.link_com[link])}" mass="{m:.17g}" fullinertia="{_v(full)}"/>')
        else:
            lines.append(f'{pad}  <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>')
        for c in children.get(si, []):
            cd = seg_dofs.get(c, [])
            end = model.dof_pos[cd[0]] - (base if link < 0 else 0.0) if cd else np.zeros(3)
            lines.append(f'{pad}  <geom type="capsule" size="0.03" fromto="0 0 0 {_v(end)}"/>')
        for mi in seg_markers.get(si, []):
            off = model.marker_offset[mi] - (base if link < 0 else 0.0)
            lines.append(f'{pad}  <site name="{model.marker_names[mi]}" pos="{_v(off)}"/>')
        for c in children.get(si, []):
            body(c, depth + 1)
        lines.append(f"{pad}</body>")

    body(base_seg, 2)
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
