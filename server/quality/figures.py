"""Motion quality of one motion, from its skeleton and frames alone (issue 11).

Every figure comes from forward kinematics of the motion as a BVH holds it, so a
produced strike and a source capture are measured the same way:

- pelvis: its lowest height, and that over the standing pelvis height (``roles``);
- lowest joint: the lowest joint origin over all frames, of the pelvis and the joints
  below it (End Sites are not joints; a floor-projected root above the pelvis is no
  body part), metres above the floor y = 0;
- heel: the lowest heel (each foot's first point, the ankle) against its height on a flat
  foot standing (``roles.standing_feet_m``): below it, the heel is in the floor (a foot
  pitched toes-up round a ball held on the floor), which no joint origin shows;
- skating: per foot, the worst horizontal travel during one contact (``contacts``), and
  the 99th percentile over all contacts;
- speeds: central differences at the clip's frame rate, no low-pass (a one-frame pop
  shows in full): the fastest joint, and the root (the pelvis: Bandai's joint 0 is a
  point on the floor);
- bone change: the largest difference between a bone's length in any frame and its
  offset in the file, for the bones below the pelvis (position channels may stretch
  them: FK alone cannot);
- flips: knee and elbow flips (``hinges``);
- pelvis travel: the pelvis's farthest horizontal distance from where it started, in
  leg lengths (``path_distance_legs`` compares two paths).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import bvh, joint_map, kinematics, units
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton
from sparring.server.quality import contacts, hinges
from sparring.server.quality import roles as rl
from sparring.server.quality.roles import Roles

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Quality:
    """The figures of one motion (metres, m/s; ``skating_m`` and ``contacts`` per foot,
    left then right for a humanoid; ``flips`` per hinge name, hinges that flip only)."""

    n_frames: int
    frame_time_s: float
    standing_pelvis_m: float
    lowest_pelvis_m: float
    pelvis_ratio: float
    lowest_joint_m: float
    lowest_joint: str
    lowest_frame: int
    lowest_heel_m: float  # the lowest ankle's height minus its flat-standing height
    skating_m: tuple[float, ...]
    contacts: tuple[int, ...]
    skating_p99_m: float  # over every contact of every foot
    peak_joint_speed_m_s: float
    fastest_joint: str
    root_speed_m_s: float
    bone_change_m: float
    flips: dict[str, int]
    pelvis_travel_legs: float

    @property
    def worst_skating_m(self) -> float:
        return max(self.skating_m, default=0.0)

    @property
    def n_flips(self) -> int:
        return sum(self.flips.values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures, metres rounded to 0.1 mm."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = round(v, 4)
            elif isinstance(v, tuple):
                d[k] = [round(x, 4) if isinstance(x, float) else x for x in v]
        return d


def speeds_m_s(gpos_m: Array, dt_s: float) -> Array:
    """``(F, J)`` joint speeds, central differences (one-sided at the ends), m/s."""
    if gpos_m.shape[0] < 2:
        return np.zeros(gpos_m.shape[:-1])
    return np.asarray(np.linalg.norm(np.gradient(gpos_m, dt_s, axis=0), axis=-1))


def bone_change_m(skeleton: Skeleton, gpos_m: Array, pelvis: int) -> float:
    """Largest change of a bone's length from its offset in the file, metres, over the
    bones below the pelvis (a pelvis under a floor-projected root, as Bandai's, moves
    by translation: that is no bone)."""
    below = skeleton.subtree(pelvis)
    below[pelvis] = False
    par = skeleton.parents[below]
    length = np.linalg.norm(gpos_m[:, below] - gpos_m[:, par], axis=-1)
    expected = np.linalg.norm(skeleton.offsets_m[below], axis=-1)
    return float(np.abs(length - expected).max(initial=0.0))


def pelvis_travel_legs(pelvis_m: Array, leg_m: float) -> float:
    """Farthest horizontal distance of ``(F, 3)`` pelvis positions from the first, in legs."""
    d = (pelvis_m - pelvis_m[:1])[:, [0, 2]]
    return float(np.linalg.norm(d, axis=-1).max(initial=0.0) / leg_m)


def path_distance_legs(
    pelvis_m: Array, leg_m: float, source_pelvis_m: Array, source_leg_m: float
) -> float:
    """Largest horizontal gap between two pelvis paths ``(F, 3)`` (frame by frame, each
    from its own first frame, each in its own leg lengths, both in one heading)."""
    a = (pelvis_m - pelvis_m[:1])[:, [0, 2]] / leg_m
    b = (source_pelvis_m - source_pelvis_m[:1])[:, [0, 2]] / source_leg_m
    return float(np.linalg.norm(a - b, axis=-1).max(initial=0.0))


def _foot_skating(
    skeleton: Skeleton, roles: Roles, gpos_m: Array, dt_s: float
) -> contacts.Contacts:
    standing = rl.standing_feet_m(skeleton, roles, gpos_m)
    return contacts.detect(gpos_m[:, roles.feet, :], standing, dt_s)


def measure(skeleton: Skeleton, grot: Array, gpos_m: Array, dt_s: float, roles: Roles) -> Quality:
    """The figures of FK output ``grot`` ``(F, J, 4)``, ``gpos_m`` ``(F, J, 3)``."""
    names = skeleton.names
    body = np.flatnonzero(skeleton.subtree(roles.pelvis))
    pelvis = gpos_m[:, roles.pelvis, 1]
    standing = rl.standing_pelvis_m(skeleton, roles, gpos_m)
    low_f, low_k = np.unravel_index(np.argmin(gpos_m[:, body, 1]), (gpos_m.shape[0], body.size))
    low_j = body[low_k]
    c = _foot_skating(skeleton, roles, gpos_m, dt_s)
    heels = roles.feet[:, 0]
    heel_standing = rl.standing_feet_m(skeleton, roles, gpos_m)[:, 0]
    v = speeds_m_s(gpos_m[:, body], dt_s)
    flipped = hinges.flips(gpos_m, grot, roles.hinges).sum(axis=0)
    return Quality(
        n_frames=int(gpos_m.shape[0]),
        frame_time_s=float(dt_s),
        standing_pelvis_m=standing,
        lowest_pelvis_m=float(pelvis.min()),
        pelvis_ratio=float(pelvis.min() / standing),
        lowest_joint_m=float(gpos_m[low_f, low_j, 1]),
        lowest_joint=names[int(low_j)],
        lowest_frame=int(low_f),
        lowest_heel_m=float((gpos_m[:, heels, 1] - heel_standing).min()),
        skating_m=tuple(float(x) for x in c.skating_m),
        contacts=tuple(int(x) for x in c.count),
        skating_p99_m=float(np.percentile(c.per_contact_m, 99)) if c.per_contact_m.size else 0.0,
        peak_joint_speed_m_s=float(v.max()),
        fastest_joint=names[int(body[np.argmax(v.max(axis=0))])],
        root_speed_m_s=float(v[:, 0].max()),  # body[0] is the pelvis
        bone_change_m=bone_change_m(skeleton, gpos_m, roles.pelvis),
        flips={n: int(k) for n, k in zip(roles.hinge_names, flipped, strict=True) if k},
        pelvis_travel_legs=pelvis_travel_legs(
            gpos_m[:, roles.pelvis], rl.leg_length_m(skeleton, roles)
        ),
    )


def measure_motion(motion: Motion, roles: Roles | None = None) -> Quality:
    """The figures of a motion; roles from its detected joint map by default."""
    if roles is None:
        roles = rl.from_joint_map(joint_map.detect(motion.skeleton))
    grot, gpos = kinematics.forward(motion.skeleton, motion.lrot, motion.lpos_m)
    return measure(motion.skeleton, grot, gpos, motion.frame_time_s, roles)


def read(path: str | Path, scale: float | None = None) -> Motion:
    """A BVH file in metres (``scale`` metres per file unit; guessed from the legs if None)."""
    return bvh.read(path, scale=units.guess_scale_file(path) if scale is None else scale)
