"""The morphology-independent pose (paper eq. 7; Kulpa, Multon & Arnaldi 2005).

A ``Rep`` holds, for any leading axes (frames, characters...):

- ``root_n``: the Hips position over the leg length (thigh + shin);
- ``spine_n``: the spine Hips -> Neck as the control points of a spline, in the
  pelvis frame, over the spine length, with their arc parameters ``spine_u``;
- ``limb_l``, ``limb_alpha``: each limb's root -> end vector in its frame (the
  clavicle for arms, the pelvis for legs) over the limb length, and its swivel;
- ``rot``: every segment's orientation in the world. On our topology the rest
  directions are shared by all characters, so an orientation is already
  dimensionless: it carries the clavicles, hips, hands, feet and head (each a
  unit direction times its bone, eq. 7's X/size(X)) and the twists that
  positions alone cannot give.

Nothing here is in metres: ``decode`` multiplies by a character's lengths.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import limb, spline, vec
from sparring.server.adapt.body import Body

Array = NDArray[np.float64]
N_SPINE = len(bd.SPINE)


@dataclass(frozen=True, eq=False)
class Rep:
    """Dimensionless poses, leading shape ``S`` (see the module docstring).

    Attributes:
        root_n: ``(*S, 3)``.
        rot: ``(*S, J, 4)`` world orientations, quaternions x,y,z,w.
        spine_n: ``(*S, 5, 3)`` spine control points in the pelvis frame.
        spine_u: ``(..., 5)`` their arc parameters (broadcast against ``S``).
        limb_l: ``(*S, 4, 3)`` la, ra, ll, rl, each in its limb frame, length <= 1.
        limb_alpha: ``(*S, 4)`` swivel angles, radians.
    """

    root_n: Array
    rot: Array
    spine_n: Array
    spine_u: Array
    limb_l: Array
    limb_alpha: Array

    def __post_init__(self) -> None:
        for name in ("root_n", "rot", "spine_n", "spine_u", "limb_l", "limb_alpha"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        s = self.root_n.shape[:-1]
        want = {
            "root_n": (*s, 3),
            "rot": (*s, bd.J, 4),
            "spine_n": (*s, N_SPINE, 3),
            "limb_l": (*s, 4, 3),
            "limb_alpha": (*s, 4),
        }
        for name, shape in want.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name} has shape {getattr(self, name).shape}, expected {shape}")
        if self.spine_u.shape[-1:] != (N_SPINE,):
            raise ValueError(f"spine_u has shape {self.spine_u.shape}, expected (..., {N_SPINE})")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.root_n.shape[:-1]

    @cached_property
    def rot_mat(self) -> Array:
        """``(*S, J, 3, 3)`` ``rot`` as matrices (what ``decode`` works with), computed
        once per ``Rep`` and carried by ``take``; read-only."""
        m = vec.mat_of_quat(self.rot)
        m.flags.writeable = False
        return m

    def take(self, index: NDArray[np.int64] | int | slice) -> Rep:
        """The poses at ``index`` along the first leading axis (frames, usually)."""
        u = self.spine_u if self.spine_u.ndim == 1 else self.spine_u[index]
        out = Rep(
            self.root_n[index],
            self.rot[index],
            self.spine_n[index],
            u,
            self.limb_l[index],
            self.limb_alpha[index],
        )
        if "rot_mat" in self.__dict__:  # already converted: slice, do not redo
            out.__dict__["rot_mat"] = self.rot_mat[index]
        return out


def limb_frames(grot: Array) -> Array:
    """``(..., 4, 4)`` world orientation of each limb's frame."""
    return grot[..., bd.LIMB_FRAME, :]


def swivel_refs(frame_rot: Array) -> Array:
    """``(..., 4, 3)`` the swivel reference a_i of each limb, in the world."""
    return vec.rotate(frame_rot, bd.SWIVEL_REF)


#: Sign of each limb's swivel reference (+X or -X of its frame, see ``body.SWIVEL_REF``).
_SWIVEL_SIGN = bd.SWIVEL_REF[:, :1]


def swivel_refs_mat(frame_mat: Array) -> Array:
    """``(..., 4, 3)`` ``swivel_refs`` from limb frames as matrices ``(..., 4, 3, 3)``:
    the references are +-X, so they are the frames' first columns."""
    return frame_mat[..., :, 0] * _SWIVEL_SIGN


def encode(gpos_m: Array, grot: Array, body: Body) -> Rep:
    """The representation of humanoid poses (world positions and orientations, as
    ``kinematics.forward`` gives them, ``(..., J, 3)`` and ``(..., J, 4)``) of a
    body broadcastable against their leading axes."""
    leg = body.leg_m()[..., None]
    root = gpos_m[..., 0, :]
    hips_rot = grot[..., 0:1, :]
    spine_len = np.sum(body.spine_m(), axis=-1)[..., None, None]
    spine = vec.unrotate(hips_rot, gpos_m[..., bd.SPINE, :] - root[..., None, :]) / spine_len
    a_m, b_m = body.limb_m()
    frames = limb_frames(grot)
    p, m, d = (gpos_m[..., ix, :] for ix in (bd.LIMB_ROOT, bd.LIMB_MID, bd.LIMB_END))
    l_vec = vec.unrotate(frames, d - p) / (a_m + b_m)[..., None]
    alpha = limb.swivel_angle(p, m, d, swivel_refs(frames))
    return Rep(root / leg, grot, spine, spline.knots(body.spine_m()), l_vec, alpha)


#: A limb bent less than this has no swivel to speak of: its middle joint lies almost on
#: the root -> end line, so the angle is noise (Bandai's straight punches turn it 100-120
#: degrees in a frame), which a character whose arm stays bent would show as an elbow
#: swinging round. At 10 degrees the Bandai grid's strikes with a flip went from 54 to
#: 26 of 72 (accad's stayed at 21); at 20-45 degrees accad's rose to 27-29.
STRAIGHT_RAD = np.deg2rad(10.0)


def steady_swivel(alpha: Array, bend_rad: Array) -> Array:
    """Swivels ``(F, 4)`` over a clip's frames with those of nearly straight limbs
    (``bend_rad`` ``(F, 4)`` under ``STRAIGHT_RAD``) interpolated, unwrapped, between
    the nearest bent frames (held past the ends); a limb never bent keeps its own."""
    out = np.array(alpha, dtype=np.float64)
    idx = np.arange(alpha.shape[0])
    for k in range(alpha.shape[1]):
        bent = bend_rad[:, k] >= STRAIGHT_RAD
        if bent.any() and not bent.all():
            out[:, k] = np.interp(idx, idx[bent], np.unwrap(alpha[bent, k]))
    return out


def encode_clip(gpos_m: Array, grot: Array, body: Body) -> Rep:
    """``encode`` of a clip's frames ``(F, J, 3)``, ``(F, J, 4)``, with ``steady_swivel``."""
    rep = encode(gpos_m, grot, body)
    p, m, d = (gpos_m[..., ix, :] for ix in (bd.LIMB_ROOT, bd.LIMB_MID, bd.LIMB_END))
    u, w = m - p, d - m
    bend = np.arctan2(vec.norm(np.cross(u, w)), vec.dot(u, w))
    alpha = steady_swivel(rep.limb_alpha, bend)
    return Rep(rep.root_n, rep.rot, rep.spine_n, rep.spine_u, rep.limb_l, alpha)
