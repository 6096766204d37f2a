"""Planted feet in the world: what keeps a fighter's feet still while it stands on them.

Every clip the fighter plays (guard, steps, strikes) says, per frame, which foot is planted
(``contacts``: the clip's own balls of the feet, low and slow, as ``adapt.feet.detect``
finds them). A foot that becomes planted is anchored where its ball is in the world; while
the clip keeps it planted the foot stays there, ball and heel, whatever the clip, the
cross-fade between clips or the turn of a step does to the rest of the body
(``motion.legs.place``). When the clip lifts the foot, the difference between the spot and
where the clip has the foot decays (inertialisation: the foot follows the clip's own motion
at once, plus a fading offset), so nothing pops and nothing lags. It decays over
``RELEASE_SHARE`` of the swing when the clip says how long the swing is (``swing_s``), at
least ``RELEASE_S``: a foot leaving a stance that differs from the clip's (a step out of a
strike) then catches up over the swing and lands as still as the clip's, where decaying in
0.1 s whipped it across and set it down sliding.

In the guard, a foot standing further than ``SETTLE_M`` from where the guard puts it, or
turned more than ``SETTLE_RAD`` from it, takes a settling step there, lifted
``SETTLE_LIFT_M``, ``SETTLE_S`` long, one foot at a time: a strike that ended in another
stance, a step that turned the body or a change of character never leaves the feet gliding
into the guard.

A step stretched ``k`` times its clip's length (``apply``'s ``stretch``: the body travels
``k`` times as far) carries each swinging foot ``k`` times as far too: the foot's offset from
the root, horizontally, changes ``k`` times as much as in the clip from where it lifted. Its
world velocity is then ``k`` times the clip's, so it touches down as still as the clip's foot;
the clip's own foot under a stretched root would land sliding at ``(k - 1)`` times the root's
speed. Pure state and arrays; time is ``now_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import feet
from sparring.server.motion import humanoid, kinematics, legs, pose_kernels, quat, sampling
from sparring.server.motion.motion import Motion
from sparring.server.motion.skeleton import Skeleton

Array = NDArray[np.float64]
Pose = tuple[Array, Array]
RELEASE_S = 0.1
RELEASE_SHARE = 0.7
# ... and at least as long as a person's swing takes over the distance to make up: a foot
# 1 m from where a step's clip has it (a step out of a capture's kick) decayed in 0.1 s
# and whipped across at 15-20 m/s. 3 m/s on average is about 5.6 m/s at the smoothstep's peak.
RELEASE_M_S = 3.0
LIFT_SHARE = 0.25  # ... its first quarter lifting the foot where it stood, not sliding it
SETTLE_M = 0.06
SETTLE_RAD = np.radians(12.0)
SETTLE_S = 0.28
SETTLE_LIFT_M = 0.06
# The toes lie flat or above: their tip joint sits mid-way up the toes, so a tip under the
# toe base's standing height would put the skinned toes (server/body) into the floor.
TOE_FLOOR_M = humanoid.TOE_BASE_HEIGHT_M
BALL_FLOOR_M = humanoid.TOE_BASE_HEIGHT_M  # a planted ball's height: on the floor
LAND_S = 0.08  # a foot planted above (or under) the floor reaches it in this time
#: A held foot's leg straightens at most this far; past it the hips come down (at most
#: ``MAX_DROP_M``), as a person's do in a long stride, rather than the foot being dragged.
REACH_SHARE = 0.985
MAX_DROP_M = 0.06
DROP_M_S = 0.6  # ... and at most this fast, down or back up


def contacts(motion: Motion) -> NDArray[np.bool_]:
    """``(F, 2)`` planted flags (left, right) of a humanoid clip, from its own feet."""
    balls = kinematics.positions(motion)[:, legs.leg_joints(motion.skeleton)[:, 3]]
    return feet.detect(balls, motion.frame_time_s)


def planted_at(flags: NDArray[np.bool_], t_s: float, frame_time_s: float, loop: bool) -> Array:
    """``(2,)`` flags of the frame nearest ``t_s`` (wrapped for a loop, else clamped)."""
    n = flags.shape[0]
    k = round(t_s / frame_time_s)
    k = k % max(n - 1, 1) if loop else min(max(k, 0), n - 1)
    return flags[k]


def until_planted(flags: NDArray[np.bool_], t_s: float, frame_time_s: float) -> Array:
    """``(2,)`` clip seconds from ``t_s`` until each foot is next planted in ``flags``
    ``(F, 2)`` (0 if it is now; the clip's end if it never is)."""
    n = flags.shape[0]
    k = min(max(round(t_s / frame_time_s), 0), n - 1)
    ahead = flags[k:]
    first = np.where(ahead.any(axis=0), np.argmax(ahead, axis=0), n - k)
    return np.asarray(first * frame_time_s, dtype=np.float64)


@dataclass
class _Foot:
    spot: Pose | None = None  # the planted ball (m) and foot rotation, world
    offset: Pose | None = None  # spot minus the clip's foot when a release or settle began
    left: Pose | None = None  # the spot a settling step left
    landing: Pose | None = None  # where it comes down (fixed once carried across)
    moved_s: float = 0.0
    settling: bool = False
    touched_m: float = humanoid.TOE_BASE_HEIGHT_M  # the ball's height when it was planted
    planted_s: float = 0.0
    lifted_rel: Array | None = None  # in a stretched step: the swing's offset from the root
    release_s: float = RELEASE_S  # how long the offset takes to decay, once the foot left

    def plant(self, at: Pose, now_s: float) -> None:
        """Hold the foot from now on where it is; its ball eases down onto the floor (a
        clip's plant is detected a little before its foot lands, and a foot held there
        would hover through the whole guard)."""
        self.spot, self.offset, self.settling = (at[0].copy(), at[1].copy()), None, False
        self.touched_m, self.planted_s = float(at[0][1]), now_s

    def held(self, now_s: float) -> Pose:
        """The planted ball and foot rotation this tick."""
        assert self.spot is not None
        ball = self.spot[0].copy()
        ball[1] = BALL_FLOOR_M + (self.touched_m - BALL_FLOOR_M) * (
            1.0 - sampling.smoothstep((now_s - self.planted_s) / LAND_S)
        )
        return ball, self.spot[1]

    def leave(
        self, free: Pose, now_s: float, settling: bool, swing_s: float = 0.0,
        at: Pose | None = None,
    ) -> None:  # fmt: skip
        """Start leaving the spot (or ``at``, where a settling step cut short has the foot)
        for where the clip has the foot (``free``), the clip planting it again ``swing_s``
        later (0: not known)."""
        start = self.held(now_s) if at is None else at
        rot = quat.mul(start[1], quat.inv(free[1]))
        self.offset, self.moved_s, self.settling = (start[0] - free[0], rot), now_s, settling
        gap_m = float(np.linalg.norm(self.offset[0][[0, 2]]))
        self.release_s = SETTLE_S if settling else max(
            RELEASE_S, RELEASE_SHARE * swing_s, gap_m / RELEASE_M_S
        )
        self.left, self.spot, self.landing = start, None, None

    def target(self, free: Pose, now_s: float) -> Pose:
        """Ball and foot rotation this tick, given where the clip has them (``free``)."""
        if self.offset is None:
            return self.held(now_s)
        u = (now_s - self.moved_s) / self.release_s
        s = sampling.smoothstep(u)
        if self.settling and self.left is not None:  # a step: from the spot to the stance
            # lifted first, carried across in the middle three fifths, set down last
            across = sampling.smoothstep((u - 0.2) / 0.6)
            if u >= 0.8 and self.landing is None:
                self.landing = (free[0].copy(), free[1].copy())
            to = self.landing or free
            pos = self.left[0] + across * (to[0] - self.left[0])
            pos[1] += SETTLE_LIFT_M * np.sin(np.pi * min(max(u, 0.0), 1.0))
            return pos, quat.slerp(self.left[1], to[1], np.asarray(across))
        pos = free[0] + (1.0 - s) * self.offset[0]
        if self.release_s > RELEASE_S:  # a known swing: up with the clip first, then across
            across = sampling.smoothstep((u - LIFT_SHARE) / (1.0 - LIFT_SHARE))
            pos[[0, 2]] = free[0][[0, 2]] + (1.0 - across) * self.offset[0][[0, 2]]
        rot = quat.slerp(self.offset[1], quat.identity(), np.asarray(s))
        return pos, quat.mul(rot, free[1])


class Footing:
    """Both feet of one fighter; ``apply`` once per tick on the pose about to be shown."""

    def __init__(self) -> None:
        self._feet = (_Foot(), _Foot())
        self.legs_m = np.zeros((2, 4, 3))  # hip, knee, ankle, ball per side, last pose (m)
        self._drop, self._dropped_s = 0.0, 0.0  # how far the hips are lowered (m), and when

    def reset(self) -> None:
        """Forget the spots (the fighter was placed elsewhere)."""
        self._feet = (_Foot(), _Foot())
        self._drop = 0.0

    def apply(
        self,
        skel: Skeleton,
        pose: Pose,
        planted: Array,
        now_s: float,
        settle: bool,
        stretch: float = 1.0,
        swing_s: Array | None = None,
        lower_hips: bool = False,
    ) -> Pose:
        """The pose with its legs on the feet; ``planted`` ``(2,)`` from the clip;
        ``settle``: the clip is the guard, so feet out of its stance may step into it;
        ``stretch``: the clip is a step ``stretch`` times as long as its own; ``swing_s``
        ``(2,)``: how long until the clip plants each foot (s; ``until_planted``);
        ``lower_hips``: the hips may come down for a held foot out of reach (not in an
        adapted strike, whose root is solved with its strike point)."""
        root, lrot = (np.ascontiguousarray(a, dtype=np.float64) for a in pose)
        ix = pose_kernels.leg_index(skel)
        bones = (ix.parents, ix.offsets_m, ix.legs)
        grot, gpos = pose_kernels.forward(ix.parents, ix.offsets_m, root, lrot)
        free_m, free_q = gpos[ix.legs[:, 3]], grot[ix.legs[:, 2]]
        ball_m, foot_q = free_m.copy(), free_q.copy()
        weight = np.zeros(2)
        for side, foot in enumerate(self._feet):
            carried = _swing(foot, bool(planted[side]), free_m[side] - root, stretch)
            free = (free_m[side] + carried, free_q[side])
            may_settle = settle and not self._feet[1 - side].settling
            swing = 0.0 if swing_s is None else float(swing_s[side])
            if self._advance(foot, bool(planted[side]), free, now_s, may_settle, swing):
                (ball_m[side], foot_q[side]), weight[side] = foot.target(free, now_s), 1.0
            elif carried.any():
                ball_m[side], weight[side] = free[0], 1.0
        _above_floor(ix, ball_m, foot_q, weight)
        want = _hips_drop(ix, gpos, ball_m, foot_q, weight) if lower_hips else 0.0
        most = DROP_M_S * min(max(now_s - self._dropped_s, 0.0), 0.1)  # no jump of the hips
        drop = self._drop = min(max(want, self._drop - most), self._drop + most)
        self._dropped_s = now_s
        if drop > 0.0:
            root = root - [0.0, drop, 0.0]
            grot, gpos = pose_kernels.forward(ix.parents, ix.offsets_m, root, lrot)
        if weight.any():
            lrot = pose_kernels.place(*bones, lrot, ball_m, foot_q, weight, grot, gpos)
            grot, gpos = pose_kernels.refresh_legs(*bones, ix.tips, grot, gpos, lrot)
        self.legs_m = gpos[ix.legs]
        return root, pose_kernels.clear_toes(*bones, ix.tips, lrot, grot, gpos, TOE_FLOOR_M)

    def reach(self, skel: Skeleton) -> Array:
        """``(2,)`` each leg's hip-to-ankle distance over its length in the last pose
        ``apply`` gave (1: straight; a held foot past about 0.97 is being dragged)."""
        ix = pose_kernels.leg_index(skel)
        bone = np.linalg.norm(ix.offsets_m[ix.legs[:, 1:3]], axis=-1).sum(axis=1)
        return np.asarray(np.linalg.norm(self.legs_m[:, 2] - self.legs_m[:, 0], axis=-1) / bone)

    @staticmethod
    def _advance(
        f: _Foot, planted: bool, free: Pose, now_s: float, settle: bool, swing_s: float
    ) -> bool:
        """One foot's state this tick; True while it is held or on its way somewhere."""
        if f.settling:
            if not planted and not settle:
                # The clip (a strike, a step) lifts it: the foot goes on from where the
                # step has it. Finishing the step instead froze a kicking foot in the air
                # at the step's landing, then whipped it to the kick (17.8 m/s).
                f.leave(free, now_s, settling=False, at=f.target(free, now_s))
                return True
            if now_s - f.moved_s < SETTLE_S:
                return True
            f.plant(f.landing or free, now_s)
        if planted:
            if f.spot is None and (f.offset is None or f.settling):
                f.plant(free, now_s)
            elif f.spot is None:  # landing while still leaving: land where the foot is now
                f.plant(f.target(free, now_s), now_s)
            elif settle and _out_of_stance(f.spot, free):
                f.leave(free, now_s, settling=True)
            return True
        if f.spot is not None:
            f.leave(free, now_s, settling=False, swing_s=swing_s)
        if f.offset is not None and now_s - f.moved_s < f.release_s:
            return True
        f.offset = None
        return False


def _above_floor(ix: pose_kernels.LegIndex, ball_m: Array, foot_q: Array, weight: Array) -> None:
    """Raise any foot, held or free, whose ball is under the floor or whose heel is lower
    than on a flat foot (pitched toes-up), in place: a blend's fading offset or a clip's
    lifting foot otherwise dips a sole 2-3 cm into the floor (a kick's lift-off)."""
    for side, (x, y, z, w) in enumerate(foot_q.tolist()):
        a, b, c = ix.offsets_m[ix.legs[side, 3]].tolist()  # the ball from the ankle (foot frame)
        down = 2.0 * (x * y + w * z) * a + (1.0 - 2.0 * (x * x + z * z)) * b
        down += 2.0 * (y * z - w * x) * c  # the ball's height over the ankle, rotated
        floor = BALL_FLOOR_M + max(down - b, 0.0)
        if ball_m[side, 1] < floor - 1e-9:
            ball_m[side, 1], weight[side] = floor, 1.0


def _hips_drop(
    ix: pose_kernels.LegIndex, gpos: Array, ball_m: Array, foot_q: Array, weight: Array
) -> float:
    """How far (m) to lower the root so that each fully held foot's ankle is within
    ``REACH_SHARE`` of its leg's length from the hip; ``gpos`` ``(J, 3)`` the pose's joints.
    A foot not held keeps above the floor."""
    room = min((gpos[ix.legs[side, 3], 1] - BALL_FLOOR_M for side in range(2)
                if weight[side] < 1.0), default=MAX_DROP_M)  # fmt: skip
    most = float(min(MAX_DROP_M, room))
    if most <= 0.0:
        return 0.0
    return pose_kernels.hips_drop(ix.offsets_m, ix.legs, gpos, ball_m, foot_q, weight,
                                  REACH_SHARE, most)  # fmt: skip


def _swing(f: _Foot, planted: bool, rel_m: Array, stretch: float) -> Array:
    """``(3,)`` what a stretched step adds to a swinging foot: ``stretch - 1`` times the
    horizontal change of its offset from the root (``rel_m``) since it lifted."""
    if f.lifted_rel is None:
        if planted or stretch == 1.0:
            return np.zeros(3)
        f.lifted_rel = rel_m * [1.0, 0.0, 1.0]
    carried = (stretch - 1.0) * (rel_m * [1.0, 0.0, 1.0] - f.lifted_rel)
    if planted:  # it lands where it was carried to, and is held there
        f.lifted_rel = None
    return carried


def _out_of_stance(spot: Pose, free: Pose) -> bool:
    far = np.linalg.norm((spot[0] - free[0])[[0, 2]]) > SETTLE_M
    return bool(far or quat.angle(quat.mul(quat.inv(spot[1]), free[1])) > SETTLE_RAD)


def hold(
    skel: Skeleton,
    lrot: Array,
    root_m: Array,
    planted: NDArray[np.bool_],
    dt_s: float,
    settle: NDArray[np.bool_] | None = None,
) -> Array:
    """A whole motion's legs on its planted feet, frame by frame as the live fighter does.

    Args:
        lrot: ``(F, J, 4)``; root_m: ``(F, 3)``; planted: ``(F, 2)`` per frame and foot.
        settle: ``(F,)`` frames that may take settling steps (the guard), default none.

    Returns:
        ``(F, J, 4)`` local rotations, only the legs' changed.
    """
    footing = Footing()
    may = np.zeros(len(lrot), bool) if settle is None else settle
    out = np.empty_like(lrot)
    for k in range(len(lrot)):
        out[k] = footing.apply(skel, (root_m[k], lrot[k]), planted[k], k * dt_s, bool(may[k]))[1]
    return out
