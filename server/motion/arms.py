"""An arm of a humanoid pose moved so its fist goes somewhere else: two-bone IK, pure.

Glossary: quaternions x, y, z, w (as scipy); ``lrot``/``grot`` local/global rotations;
``fist``: the ``LeftFist``/``RightFist`` joint, the arm's end (shoulder = ``*Arm``,
elbow = ``*ForeArm``, wrist = ``*Hand``).

The elbow keeps the side it bulges to in the given pose (its pole is the posed elbow's
offset from the shoulder-fist line), so moving a fist never flips an elbow; the hand
keeps its rotation relative to the forearm, so the fist stays where the forearm points.
Only the shoulder and elbow rotations change: bone lengths are untouched.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import ik, kinematics, quat
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
_ELBOW_REST_POLE = np.array([0.0, 0.0, -1.0])  # T-pose: the elbows point back


def arm_joints(skel: Skeleton, fist: str) -> tuple[int, int, int]:
    """Shoulder, elbow and fist joint indices of the arm ending at ``fist``."""
    side = fist[: -len("Fist")]
    return skel.index(side + "Arm"), skel.index(side + "ForeArm"), skel.index(fist)


def _pole(shoulder: Array, elbow: Array, fist: Array) -> Array:
    axis = fist - shoulder
    axis /= max(float(np.linalg.norm(axis)), 1e-12)
    off = (elbow - shoulder) - float((elbow - shoulder) @ axis) * axis
    return off if float(np.linalg.norm(off)) > 1e-3 else np.array([0.0, -1.0, 0.0])


def shift_fist(skel: Skeleton, root_m: Array, lrot: Array, fist: str, offset_m: Array) -> Array:
    """``lrot`` ``(J, 4)`` with the arm of ``fist`` moved so the fist is ``offset_m`` ``(3,)``
    (world, metres) from where the pose has it (as near as the arm reaches)."""
    if not np.any(offset_m):
        return lrot
    grot, gpos = kinematics.forward(skel, lrot, kinematics.pose_lpos(skel, root_m))
    arm, fore, end = arm_joints(skel, fist)
    shoulder, elbow, now = gpos[arm], gpos[fore], gpos[end]
    goal = now + np.asarray(offset_m, dtype=np.float64)
    upper, lower = ik.chain_lengths(shoulder, elbow, now)
    sol = ik.solve(shoulder, goal, upper, lower, _pole(shoulder, elbow, now))
    lower_rest = quat.apply(quat.inv(grot[fore]), now - elbow)  # the forearm's own frame
    a, b = ik.bone_rotations(
        grot[skel.parents[arm]], skel.offsets_m[fore], lower_rest, _ELBOW_REST_POLE,
        shoulder, sol.mid_m, sol.end_m,
    )  # fmt: skip
    out = lrot.copy()
    out[arm], out[fore] = a, b
    return out
