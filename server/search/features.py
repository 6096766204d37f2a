"""Per-pose search features: the fighter's root frame, and q_r from the adaptation's
morphology-independent representation (paper 3.2, [14]).

**Root frame** (CONVENTIONS.md, and how ``server/behaviour`` plays clips): origin on
the floor under the pelvis, +Y up, **+Z where the fighter faces**. The facing is not
the pelvis heading: a bladed guard turns the pelvis about 30 degrees off it (the
built-in guard: pelvis -30 degrees, feet line +22 degrees). So each clip carries one
facing yaw, constant over the clip (the behaviour plays a strike without turning):

- built-in library: the authored +Z (yaw 0); its clips face +Z at frame 0;
- captures: estimated (``estimate_facing``): the floor direction from the pelvis at
  the strike's first start frame to the strike point at contact, since a fighter
  faces what it strikes (on the built-in strikes this estimate is within 5 degrees
  of +Z, 14 for the "free" ones); non-strikes use the stance (rear to front foot).

A target straight ahead of the fighter is then ``(0, y, z > 0)`` for the query, the
behaviour and every clip of the database alike.

**Posture cloud** (q_r): the pose is encoded on its own body
(``sparring.server.adapt.representation.encode``) and drawn on one canonical body, the
built-in actor scaled to unit height: hips from the leg-normalised root, chest and
neck from the normalised spine points, wrists and ankles from the normalised limb
vectors l_i, elbows and knees from the swivel angles alpha_i, head and toes (the
balls of the feet) from the segment orientations. Any character or performer thus
gives the posture the actor would have, in units of the actor's height, and
Kovar's alignment still applies to it as to any point cloud.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import limb, vec
from sparring.server.adapt import representation as rp
from sparring.server.motion import joint_map, quat
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton
from sparring.server.search.align import inverse_transform

F64 = NDArray[np.float64]

#: The points of a posture cloud, by canonical role.
FEATURE_ROLES: tuple[str, ...] = (
    "hips", "chest", "head",
    "elbow_left", "wrist_left", "knee_left", "ankle_left", "toe_left",
    "elbow_right", "wrist_right", "knee_right", "ankle_right", "toe_right",
)  # fmt: skip

#: Kovar weights of the role points (the arms and feet carry the strike).
FEATURE_WEIGHTS = np.array([2.0, 1.0, 1.0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1])

#: Index permutation exchanging left and right roles (for mirrored copies).
MIRROR = np.array(
    [
        FEATURE_ROLES.index(
            r.replace("_left", "_tmp").replace("_right", "_left").replace("_tmp", "_right")
        )
        for r in FEATURE_ROLES
    ]
)

_J = {name: i for i, name in enumerate(bd.reference_skeleton().names)}


@cache
def canonical_body() -> bd.Body:
    """The built-in actor's bones over its height: the body every posture is drawn on."""
    from sparring.server.motion import characters

    actor = characters.load(Path(str(resources.files("sparring.server.library") / "actor.json")))
    body = bd.body_of(actor.skeleton)
    return bd.Body(body.bone_m / actor.height_m, body.hips_rest_m / actor.height_m)


def _child(parent_pos: F64, rot: F64, joint: str) -> F64:
    """A joint placed from its parent's position and world orientation on the canonical body."""
    j = _J[joint]
    p = int(bd.parents()[j])
    return parent_pos + vec.rotate(rot[..., p, :], bd.rest_dirs()[j] * canonical_body().bone_m[j])


def draw(rep: rp.Rep) -> F64:
    """``(..., P, 3)`` the ``FEATURE_ROLES`` points of ``rep`` on the canonical body
    (world axes, unit = its height)."""
    body, rot = canonical_body(), rep.rot
    hips = rep.root_n * body.leg_m()
    spine = hips[..., None, :] + vec.rotate(rot[..., :1, :], rep.spine_n) * body.spine_m().sum()
    chest, neck = spine[..., 3, :], spine[..., 4, :]
    roots = np.stack(
        [_child(_child(chest, rot, f"{s}Shoulder"), rot, f"{s}Arm") for s in ("Left", "Right")]
        + [_child(hips, rot, f"{s}UpLeg") for s in ("Left", "Right")],
        axis=-2,
    )
    frames = rp.limb_frames(rot)
    a, b = body.limb_m()
    ends = roots + vec.rotate(frames, rep.limb_l) * (a + b)[:, None]
    swivel = limb.swivel_dir(vec.unit(ends - roots), rep.limb_alpha, rp.swivel_refs(frames))
    mids = limb.middle(roots, ends, swivel, a, b)
    toes = [_child(ends[..., k, :], rot, f"{s}ToeBase") for k, s in ((2, "Left"), (3, "Right"))]
    side = [
        (mids[..., i, :], ends[..., i, :], mids[..., i + 2, :], ends[..., i + 2, :], toes[i])
        for i in (0, 1)
    ]
    return np.stack((hips, chest, _child(neck, rot, "Head"), *side[0], *side[1]), axis=-2)


def humanoid_cloud(motion: Motion) -> F64:
    """``(F, P, 3)`` canonical posture points of every frame, world axes (any skeleton:
    the humanoid as is, a capture through its joint map, as ``offline.clip_of``)."""
    return humanoid_cloud_and_contacts(motion)[0]


def humanoid_cloud_and_contacts(motion: Motion) -> tuple[F64, NDArray[np.bool_]]:
    """``humanoid_cloud`` and the ``(F, 2)`` feet's contacts (left, right) on the humanoid
    as the planner sees them (``offline.Clip.planted``), from one conversion."""
    from sparring.server.adapt import offline

    clip = offline.clip_of(motion)
    return draw(rp.encode_clip(clip.gpos_m, clip.grot, clip.body)), clip.planted()


def role_joints(skeleton: Skeleton) -> dict[str, str]:
    """Role -> joint name for this skeleton's convention (JointMapError if none fits)."""
    return dict(joint_map.detect(skeleton).names)


def heading_rad(positions_m: F64, skeleton: Skeleton, roles: dict[str, str]) -> F64:
    """``(...)`` pelvis heading (perpendicular to the right-to-left hip line), radians.

    Not the facing (see the module docstring); ``estimate_facing`` starts from it only
    for clips that strike nothing.
    """
    left = (
        positions_m[..., skeleton.index(roles["hip_left"]), :]
        - positions_m[..., skeleton.index(roles["hip_right"]), :]
    )
    # forward = left x up, so that +X (left) maps to +Z (forward) as in CONVENTIONS.md
    return np.asarray(np.arctan2(-left[..., 2], left[..., 0]))


def estimate_facing(
    positions_m: F64, skeleton: Skeleton, roles: dict[str, str], strike_joint: str,
    start: int, contact: int,
) -> float:  # fmt: skip
    """A capture's facing yaw: from the pelvis at ``start`` towards the strike point at
    ``contact`` (``strike_joint`` "" or ``contact`` < 0: the stance, rear to front foot)."""
    if strike_joint and contact >= 0:
        d = positions_m[contact, skeleton.index(strike_joint)]
        d = d - positions_m[start, skeleton.index(roles["hips"])]
        if np.hypot(d[0], d[2]) > 1e-6:
            return float(np.arctan2(d[0], d[2]))
    from sparring.server.library import annotate

    f = annotate.stance_forward(positions_m[:1], joint_map.detect(skeleton))
    return float(np.arctan2(f[0], f[2]))


def root_frames(hips_m: F64, facing_rad: float) -> F64:
    """``(..., 3)`` root frames yaw_rad, x_m, z_m: the floor under ``hips_m`` ``(..., 3)``,
    facing ``facing_rad``."""
    yaw = np.full(hips_m.shape[:-1], float(facing_rad))
    return np.stack((yaw, hips_m[..., 0], hips_m[..., 2]), axis=-1)


def in_root_frame(points_m: F64, frames: F64) -> F64:
    """Points ``(..., K, 3)`` expressed in the root frames ``(..., 3)``."""
    f = frames[..., None, :]
    return inverse_transform(points_m, f[..., 0], f[..., 1], f[..., 2])


def clip_postures(cloud: F64, facing_rad: float) -> F64:
    """``(F, P, 3)`` a clip's canonical clouds (world axes) in their own root frames."""
    return in_root_frame(cloud, root_frames(cloud[:, 0], facing_rad))


def posture(
    skeleton: Skeleton, lrot: F64, lpos_m: F64, height_m: float, roles: dict[str, str] | None = None
) -> F64:
    """The search posture q_r ``(P, 3)`` of one pose (``lrot`` ``(J, 4)``, ``lpos_m``
    ``(J, 3)``) **given in the fighter's root frame** (origin on the floor under it,
    +Z where it faces), as the behaviour holds the pose it plays.

    The cloud stays in that frame (it is not re-rooted on the pelvis heading), so the
    target and the alignment the search returns are in it too. ``height_m`` is only
    checked: the representation normalises by the body's own lengths. ``roles`` is
    unused (kept for callers of the position stand-in this replaced).
    """
    del roles
    if not height_m > 0:
        raise ValueError(f"height must be positive, got {height_m}")
    rot = np.asarray(lrot, dtype=np.float64)[None]
    pos = np.asarray(lpos_m, dtype=np.float64)[None]
    return humanoid_cloud(Motion(skeleton, quat.normalize(rot), pos, 1.0 / 30.0))[0]
