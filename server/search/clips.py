"""One clip reduced to what the search needs: posture clouds, root frames, strike path.

Everything is at the actor's scale in the capture's own floor coordinates (takes
need not be aligned: each pose carries its root frame). A clip is built once from a
``Motion`` and its annotation; the benchmark's generated libraries derive perturbed,
mirrored and time-warped copies from these arrays without going back to the BVH.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import kinematics
from sparring.server.motion.motion import Motion
from sparring.server.search import features

F64 = NDArray[np.float64]

#: Strike orders (CONVENTIONS.md); a clip's order code is its index here, -1 for none.
ORDERS: tuple[str, ...] = ("kick-left", "kick-right", "punch-left", "punch-right")

#: A strike may start at most this many frames before its contact (1 s at 30 Hz): the
#: leaves are the wind-up poses, not a whole take's idle lead-in.
MAX_LEAD_FRAMES = 30
#: The least time from a strike's start frame to its contact, seconds, by kind: a person's
#: fastest strikes take about this long from the guard (accad-male2, strike point above
#: 1 m/s to contact: straight punches 0.17-0.23 s, kicks 0.30-0.47 s). A start closer to
#: contact than this would have the blend from the fighter's pose throw the strike point
#: (a roundhouse entered 4 frames before contact put the foot from the floor to head
#: height in two frames), so the search never returns one.
MIN_LEAD_S = {"punch": 0.15, "kick": 0.3}
#: Frames after the contact that still count as the strike passing the target.
HIT_TAIL_FRAMES = 6


def order_code(kind: str, side: str | None) -> int:
    """Index in ``ORDERS`` of a (type, side) pair, or -1 for guards, steps and the rest."""
    name = f"{kind}-{side}"
    return ORDERS.index(name) if name in ORDERS else -1


def parse_order(order: str) -> int:
    """Index of an order such as ``"kick-left"`` (ValueError naming the valid ones)."""
    if order not in ORDERS:
        raise ValueError(f"unknown order {order!r}: expected one of {', '.join(ORDERS)}")
    return ORDERS.index(order)


@dataclass(frozen=True)
class DefenceInfo:
    """A defence clip's annotation (type ``"defence"``): block, slip or duck, the zone it
    covers (head, trunk), its blocking fist joint (None: no single arm) and the frame it
    is in place. No order serves a defence (its order code is -1): it adds no leaves."""

    defence: str
    zone: str
    block_joint: str | None
    cover_frame: int


@dataclass(frozen=True, eq=False)
class ClipFeatures:
    """A clip as the search sees it (F frames, P = len(FEATURE_ROLES) points).

    Attributes:
        name, kind, side: identity and annotation (``kind``: kick, punch, guard, step...).
        strike_joint: the annotated striking joint ("" for non-strikes).
        contact_frame: the annotated moment of impact (-1 for non-strikes).
        poses: ``(F, P, 3)`` posture clouds (``features``: canonical body, unit height),
            each in its own root frame.
        roots: ``(F, 3)`` root frame of each pose: yaw_rad (the clip's facing, the same
            for every frame), x_m, z_m (the floor under the pelvis), capture coordinates.
        strike_m: ``(F, 3)`` strike point in the capture's coordinates, metres.
        defence: a defence clip's annotation (None for the rest).
    """

    name: str
    kind: str
    side: str | None
    strike_joint: str
    contact_frame: int
    poses: F64
    roots: F64
    strike_m: F64
    min_lead_frames: int = 0  # start frames end this many frames before the contact
    defence: DefenceInfo | None = None

    def __post_init__(self) -> None:
        f = self.poses.shape[0]
        if self.poses.shape != (f, len(features.FEATURE_ROLES), 3) or f == 0:
            raise ValueError(f"{self.name}: poses has shape {self.poses.shape}")
        if self.roots.shape != (f, 3) or self.strike_m.shape != (f, 3):
            raise ValueError(
                f"{self.name}: roots {self.roots.shape} / strike {self.strike_m.shape}"
            )
        if self.order >= 0 and not 0 <= self.contact_frame < f:
            raise ValueError(f"{self.name}: contact frame {self.contact_frame} outside 0..{f - 1}")
        if self.defence is not None and not 0 <= self.defence.cover_frame < f:
            raise ValueError(
                f"{self.name}: cover frame {self.defence.cover_frame} outside 0..{f - 1}"
            )

    @property
    def order(self) -> int:
        return order_code(self.kind, self.side)

    @property
    def n_frames(self) -> int:
        return int(self.poses.shape[0])

    @property
    def first_start(self) -> int:
        """First frame a strike may start from (``MAX_LEAD_FRAMES`` before contact)."""
        return max(0, self.contact_frame - MAX_LEAD_FRAMES) if self.order >= 0 else 0

    @property
    def n_starts(self) -> int:
        """Start frames: ``first_start`` to ``min_lead_frames`` before the contact (at least
        one; none for guards and steps, which no order returns: they add no leaves)."""
        if self.order < 0:
            return 0
        return max(1, self.contact_frame + 1 - self.min_lead_frames - self.first_start)

    @property
    def hit_stop(self) -> int:
        """End (exclusive) of the frames where the strike may meet the target."""
        return (
            min(self.n_frames, self.contact_frame + HIT_TAIL_FRAMES + 1) if self.order >= 0 else 0
        )


def from_motion(
    motion: Motion,
    *,
    name: str,
    kind: str,
    side: str | None,
    strike_joint: str,
    contact_frame: int,
    actor_height_m: float,
    facing_rad: float | None = None,
    defence: DefenceInfo | None = None,
) -> ClipFeatures:
    """Search features of a motion (any joint-map convention, capture coordinates).

    ``facing_rad``: the clip's facing yaw (built-in clips: 0, the authored +Z); None
    estimates it (``features.estimate_facing``). ``actor_height_m`` is only checked:
    the postures are drawn on the canonical body (``features``), the strike path stays
    in the capture's metres. ``defence``: a defence clip's annotation, kept as it is.
    """
    if not actor_height_m > 0:
        raise ValueError(f"{name}: actor height must be positive, got {actor_height_m}")
    skel = motion.skeleton
    roles = features.role_joints(skel)
    gpos = kinematics.positions(motion)
    is_strike = order_code(kind, side) >= 0
    joint, contact = (strike_joint, contact_frame) if is_strike else ("", -1)
    if facing_rad is None:
        start = max(0, contact - MAX_LEAD_FRAMES)
        facing_rad = features.estimate_facing(gpos, skel, roles, joint, start, contact)
    roots = features.root_frames(gpos[:, skel.index(roles["hips"])], facing_rad)
    cloud, planted = features.humanoid_cloud_and_contacts(motion)
    poses = features.clip_postures(cloud, facing_rad)
    strike = gpos[:, skel.index(joint)] if is_strike else np.zeros((motion.n_frames, 3))
    lead = round(MIN_LEAD_S.get(kind, 0.0) / motion.frame_time_s) if is_strike else 0
    if is_strike:
        lead = stance_lead(planted, contact, lead)
    return ClipFeatures(name, kind, side, joint, contact, poses, roots, strike, lead, defence)


def stance_lead(planted: NDArray[np.bool_], contact: int, lead: int) -> int:
    """Frames before ``contact`` the last start frame is: at least ``lead``, and back to
    the last frame with both feet planted (``planted`` ``(F, 2)``), so a strike starts
    from a stance. A start after the kicking foot's lift-off, or in the middle of a skip
    in, has the blend from the guard throw a foot the capture had already moved (a push
    kick entered 0.3 s before contact: the kicking foot from the floor to head height in
    9 frames, the support foot dragged 0.7 m). A clip with no such frame keeps ``lead``."""
    both = np.flatnonzero(planted[: max(contact + 1 - lead, 0), :].all(axis=1))
    return contact - int(both[-1]) if both.size else lead
