"""Dense per-frame channels of a clip, sampled from its keys, and left/right mirroring.

Mirroring a right-side strike into the left one, across the fighter's X = 0 plane,
is done *about the guard*: both sides start from the same bladed guard (left foot
forward), so what is mirrored is each channel's departure from the guard, not the
absolute pose (mirroring the absolute pose would start the left strikes in the
opposite stance). The one exception is a kicking leg in the air, whose thigh is
mirrored in the world so the kick flies along the mirrored path whatever the hips do.

The reflection itself (points, rotation axes, quaternions, side names) is the general
one of ``sparring.server.motion.mirror``, which mirrors captures whole (no guard to
mirror about); only the about-the-guard bookkeeping lives here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from sparring.server.library.authoring import interp
from sparring.server.library.authoring.keyframes import (
    Contact,
    KeyClip,
    Pose,
    quat_to_rotvec,
    rotvec_to_quat,
)
from sparring.server.motion import quat
from sparring.server.motion.mirror import AXIAL, POLAR, reflect_quat, swap_side_name

Array = NDArray[np.float64]
_SWING = ("Leg", "Foot", "ToeBase")


@dataclass(frozen=True, eq=False)
class Timeline:
    """``channels``: name -> ``(F, n)`` per-frame values (see ``keyframes``), plus contacts."""

    channels: dict[str, Array]
    contacts: tuple[Contact, ...]
    frame_time_s: float

    @property
    def n_frames(self) -> int:
        return int(next(iter(self.channels.values())).shape[0])


def sample(clip: KeyClip, frame_time_s: float) -> Timeline:
    """Every channel of ``clip`` at ``round(duration / frame_time) + 1`` frames."""
    n = round(clip.duration_s / frame_time_s) + 1
    t = np.arange(n) * frame_time_s
    chans = {k: interp.sample(clip.times_s, v, t) for k, v in clip.channels.items()}
    return Timeline(chans, clip.contacts, frame_time_s)


def _pelvis(ch: dict[str, Array]) -> Array:
    return quat.mul(quat.yaw_rotation(ch["yaw"][:, 0]), rotvec_to_quat(ch["rot:Hips"]))


def _mirror_rot(name: str, ch: dict[str, Array], out: dict[str, Array], g: Pose) -> Array:
    src = swap_side_name(name)
    joint = name.split(":", 1)[1]
    if joint.endswith("UpLeg"):  # the thigh mirrored in the world frame
        world = reflect_quat(quat.mul(_pelvis(ch), rotvec_to_quat(ch[src])))
        return quat_to_rotvec(quat.mul(quat.inv(_pelvis(out)), world))
    if joint.endswith(_SWING):  # the rest of a leg, mirrored as it is
        return ch[src] * AXIAL
    delta = quat.mul(quat.inv(rotvec_to_quat(g[src])), rotvec_to_quat(ch[src]))
    return quat_to_rotvec(quat.mul(rotvec_to_quat(g[name]), reflect_quat(delta)))


def _mirror_contact(c: Contact, stance: dict[str, tuple[tuple[float, float], float]]) -> Contact:
    (gx, gz), gyaw = stance[c.foot]
    (mx, mz), myaw = stance[swap_side_name(c.foot)]
    toe = (mx - (c.toe_xz_m[0] - gx), mz + (c.toe_xz_m[1] - gz))
    return Contact(swap_side_name(c.foot), c.from_s, c.to_s, toe, myaw - (c.yaw_rad - gyaw))


def mirror(
    tl: Timeline, guard: Pose, stance: dict[str, tuple[tuple[float, float], float]]
) -> Timeline:
    """The other side's clip: each channel's departure from ``guard`` reflected in X = 0."""
    ch, out = tl.channels, {}
    out["root"] = guard["root"] + (ch["root"] - guard["root"]) * POLAR
    out["yaw"] = 2.0 * guard["yaw"] - ch["yaw"]
    out["rot:Hips"] = _mirror_rot("rot:Hips", ch, out, guard)
    for name in sorted(swap_side_name(n) for n in ch):
        if name.startswith(("fist:", "elbow:")):
            src = swap_side_name(name)
            out[name] = guard[name] + (ch[src] - guard[src]) * POLAR
        elif name.startswith(("ankle:", "knee:")):  # airborne legs: the pose itself
            out[name] = ch[swap_side_name(name)] * POLAR
        elif name.startswith("rot:") and name != "rot:Hips":
            out[name] = _mirror_rot(name, ch, out, guard)
    contacts = tuple(_mirror_contact(c, stance) for c in tl.contacts)
    return replace(tl, channels=out, contacts=contacts)
