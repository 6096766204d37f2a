"""One fighter: the state machine of the paper's figure 11 and the clip it is playing.

The fighter stands on the floor at ``root_m`` facing ``yaw_rad``. It plays one clip
at a time (the guard loop, a step, a strike, a defence: ``playing.Playing``), placed in
its root frame; changes of clip and of character cross-fade from the last pose shown, so
nothing pops. It moves by stepping (steps of any length, chained, and out of a strike's
recovery: ``stepping``) and turns in place in the guard or while stepping; the footing
keeps planted feet still through all of it. A block can be raised over a step
(``layering``: the upper body only). Time is passed in (``now_s``); nothing here reads a
clock or a socket.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import footing
from sparring.server.behaviour import fading, locomotion, stepping
from sparring.server.behaviour.clips import (
    ClipLibrary,
    anchored,
    leg_ratio,
    on_character,
)
from sparring.server.behaviour.covering import Cover
from sparring.server.behaviour.layering import UpperLayer, upper_body
from sparring.server.behaviour.playing import Playing
from sparring.server.behaviour.strike import StrikePlan
from sparring.server.behaviour.tracking import HeadState
from sparring.server.defence import choose, react
from sparring.server.motion import kinematics, quat, sampling
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion

if TYPE_CHECKING:
    from sparring.server.behaviour.captured import CapturedDefence

FADE_S = 0.2  # cross-fade between clips
#: In the guard the fighter turns in place towards the user, at most this fast; its planted
#: feet stay put (footing) and step round into the stance once turned too far for it.
TURN_RAD_S = np.deg2rad(60.0)
TURN_DEADBAND_RAD = np.deg2rad(3.0)
CHARACTER_FADE_S = 0.35  # cross-fade when the body changes
DEFENCE_FADE_S = 0.05  # defences start from the guard, and a block is in place in 0.13 s


class State(StrEnum):
    GUARD = "guard"
    MOVING = "moving"
    STRIKING = "striking"
    RETRACTING = "retracting"
    HOLDING = "holding"
    DEFENDING = "defending"


class Fighter:
    """A fighter's behaviour and pose; ``update`` then ``pose`` once per tick."""

    def __init__(
        self,
        fighter_id: int,
        character: Character,
        library: ClipLibrary,
        now_s: float,
        head_m: NDArray[np.float64] | None,
        hold_s: float = 2.5,
    ) -> None:
        """``hold_s``: how long after the last head sample the fighter reports holding."""
        self.id = fighter_id
        self.library = library
        self.character = character
        self.generation = 0
        self.hold_s = hold_s
        self.root_m, self.yaw_rad = locomotion.start_pose(head_m)
        self.state = State.GUARD
        self._cache: dict[tuple[str, str], Motion] = {}
        self._stance: dict[str, NDArray[np.float64]] = {}  # per character: stance_offset
        self._fade: fading.Fade | None = None  # from the last pose shown into the clip
        self._last_pose: sampling.Pose | None = None
        self._upper: tuple[str, NDArray[np.bool_]] | None = None  # a character's upper body
        self._shown: tuple[float, sampling.Pose] | None = None  # the pose of the last now_s
        self.footing = footing.Footing()
        self._lead = locomotion.HeadLead()  # how fast the user walks, for the steps
        self._turned_s = now_s
        self._stretched_s = now_s
        self._contacts: dict[int, tuple[Motion, NDArray[np.bool_]]] = {}
        self._flinch: tuple[float, NDArray[np.float64], str] | None = None  # (t_s, push, zone)
        self._cover: Cover | None = None  # a block's arm fitted to the strike's path
        self._layer: UpperLayer | None = None  # a block raised while stepping
        self.playing = self._start("guard", now_s, self.yaw_rad, fade=False)

    # -- clips -------------------------------------------------------------------

    def clip_motion(self, name: str) -> Motion:
        key = (name, self.character.name)
        if key not in self._cache:
            clip = self.library.clips[name].motion
            self._cache[key] = on_character(anchored(clip), self.library.actor, self.character)
        return self._cache[key]

    def _start(
        self, name: str, now_s: float, yaw1: float, *, fade: bool = True, kind: str | None = None
    ) -> Playing:
        kind = kind or ("guard" if name == "guard" else "step")
        if fade:  # a step's or the guard's arms take as long as their gap needs
            defence = kind == "defence"
            self._fade_from_last(now_s, DEFENCE_FADE_S if defence else FADE_S, arms=not defence)
        return Playing(kind, self.clip_motion(name), now_s, self.root_m.copy(), self.yaw_rad, yaw1)

    def _fade_from_last(
        self, now_s: float, duration_s: float, base: sampling.Pose | None = None,
        arms: bool = False,
    ) -> None:  # fmt: skip
        """Fade from the last pose shown into the playing clip: the offset between the two
        (from ``base``, the new clip's first pose; by default its pose at the first tick)
        fades out while the clip plays on, as an inertialisation does. A cross-fade
        towards the moving clip held the body back from the clip's own motion and slerped
        each joint the short way anew each tick; fading the fixed offset, a planted foot's
        leg has less to absorb (built-in library, a minute per character: skating p99
        0.53-0.88 -> 0.17-0.64 cm, worst 1.36 -> 0.71 cm)."""
        self._shown = None
        if self._last_pose is not None:
            self._fade = fading.Fade(self._last_pose, now_s, duration_s, base, arms)

    # -- behaviour ---------------------------------------------------------------

    def contact_due_s(self) -> float | None:
        """Time (s, the clock ``now_s`` runs on) of the running strike's contact, if to come."""
        p = self.playing
        if p.kind != "strike" or p.plan is None or p.contact_done:
            return None
        return p.start_s + p.plan.contact_frame * p.motion.frame_time_s

    def update(self, now_s: float, head: HeadState, hold: bool = False) -> list[str]:
        """Advance the state machine; returns what happened (``"contact"``, ``"strike_end"``).

        ``hold``: a strike is coming, so no new step starts.
        """
        happened: list[str] = []
        if head.tracking == "ok" and head.pos_m is not None:
            self._lead.update(now_s, head.pos_m)
        p = self.playing
        due_s = self.contact_due_s()
        if due_s is not None and now_s >= due_s - 1e-6:
            p.contact_done = True
            self.state = State.RETRACTING
            happened.append("contact")
        if p.done(now_s):
            self._finish(now_s)
            if p.kind == "strike":
                happened.append("strike_end")
        elif not hold and self._step_out(now_s, head):
            happened.append("strike_end")
        elif not hold and self._chains(now_s, head):
            self._finish(now_s)
        if self.playing.kind == "guard" and not hold:
            self._locomote(now_s, head)
        elif self.playing.kind == "step" and head.tracking == "ok" and head.pos_m is not None:
            self._steer_step(now_s, head.pos_m)
        return happened

    def _finish(self, now_s: float) -> None:
        p = self.playing
        if p.kind in ("step", "strike"):  # a strike that travels ends the fighter elsewhere
            self.root_m = p.end_m()
        self.yaw_rad = locomotion.wrap_rad(p.yaw(now_s) if p.kind == "step" else self.yaw_rad)
        self.playing = self._start("guard", now_s, self.yaw_rad)
        self.state = State.GUARD

    def _locomote(self, now_s: float, head: HeadState) -> None:
        if head.tracking != "ok" or head.pos_m is None:
            lost_for = now_s - head.last_s if head.last_s is not None else np.inf
            self.state = State.HOLDING if lost_for < self.hold_s else State.GUARD
            return
        choice = locomotion.choose_step(
            self.root_m, self.yaw_rad, head.pos_m, self.character.height_m
        )
        if choice.step is not None:
            self._begin_step(choice, now_s)
        else:
            self.state = State.GUARD
            self._turn_in_place(now_s, head.pos_m)

    def _step_out(self, now_s: float, head: HeadState) -> bool:
        """Step after the user from a strike's recovery (``stepping.may_step_out``), its arm
        or leg coming back to guard over the step's cross-fade, from where the feet stand."""
        p = self.playing
        if head.tracking != "ok" or head.pos_m is None:
            return False
        hips_m = float(self._shown_pose(now_s)[0][1])
        if not stepping.may_step_out(p, now_s, self.planted(now_s), hips_m,
                                     self.clip_motion("guard")):  # fmt: skip
            return False
        place = self._stance_place()
        choice = locomotion.choose_step(place, self.yaw_rad, head.pos_m, self.character.height_m)
        if choice.step is None or choice.length_m is None:
            return False
        self.root_m = place
        self._begin_step(choice, now_s)
        return True

    def _begin_step(self, choice: locomotion.StepChoice, now_s: float) -> None:
        assert choice.step is not None
        self.playing = self._start(choice.step, now_s, choice.yaw_rad)
        self.playing.stretch = stepping.stretch_for(self.playing, choice.length_m)
        self.playing.rate = self._pace(choice.rate, self.playing)
        self._stretched_s = now_s
        self.state = State.MOVING

    def _chains(self, now_s: float, head: HeadState) -> bool:
        """Whether the running step gives way now to the next (forward or back, chosen from
        where this one ends)."""
        p = self.playing
        if head.tracking != "ok" or head.pos_m is None:
            return False
        if not stepping.chains(p, now_s, self.planted(now_s)):
            return False
        h = self.character.height_m
        return locomotion.choose_step(p.end_m(), p.yaw(now_s), head.pos_m, h).length_m is not None

    def _stance_place(self) -> NDArray[np.float64]:
        """``(3,)`` where the fighter's root stands in the guard over its feet as last shown
        (the footing's legs of the last pose: no second forward kinematics)."""
        name = self.character.name
        if name not in self._stance:
            self._stance[name] = stepping.stance_offset(self.clip_motion("guard"))
        shown = self.footing.legs_m[:, 3].mean(axis=0)
        turn = quat.yaw_rotation(self.yaw_rad)
        return (shown + quat.apply(turn, self._stance[name])) * [1.0, 0.0, 1.0]

    def _pace(self, rate: float, p: Playing) -> float:
        """How fast to play the step ``p`` chosen at ``rate`` (for the actor's legs): at the
        character's own cadence, and keeping up with the user."""
        k = locomotion.cadence(leg_ratio(self.library.actor, self.character))
        return max(rate * k, self._keeping_up(p, locomotion.MAX_STEP_RATE * k))

    def _keeping_up(self, p: Playing, most: float) -> float:
        """The pace at which the step's clip carries the fighter as fast as the user walks
        (with a fifth to spare), at most ``most``."""
        travel_m = p.k() * float(np.linalg.norm(p.travel_m()[[0, 2]]))
        speed_m_s = float(np.linalg.norm(self._lead.velocity_m_s))
        need = 1.2 * speed_m_s * p.motion.duration_s / max(travel_m, 1e-3)
        return min(need, most)

    def _steer_step(self, now_s: float, head_m: NDArray[np.float64]) -> None:
        """A step ends facing the user where the user is now, not where they were when it
        began (a user circling was otherwise followed in 20-degree jumps): its end yaw
        follows them at the guard's turning rate. Its path is the clip's, from its start."""
        p = self.playing
        p.yaw1_rad += self._turn_towards(now_s, head_m, p.end_m(), p.yaw1_rad)
        if p.stretch is not None and p.t(now_s) < stepping.RESTRETCH_UNTIL * p.motion.duration_s:
            self._restretch(now_s, head_m)

    def _restretch(self, now_s: float, head_m: NDArray[np.float64]) -> None:
        """Lengthen or shorten a running step after a user still walking, so that it ends
        with them at the band's middle (``stepping.restretched``)."""
        p = self.playing
        change = stepping.RESTRETCH_PER_S * min(max(now_s - self._stretched_s, 0.0), 1.0 / 30.0)
        self._stretched_s = now_s
        mid = float(np.mean(locomotion.band_m(self.character.height_m)))
        want = stepping.restretched(p, head_m, mid, change, (1.0, 1.0))
        if want == p.stretch:
            return  # most ticks: at the middle already, or at a bound
        reach = self.footing.reach(self.character.skeleton)
        room = stepping.room(self.planted(now_s), reach, self.footing.legs_m, p.travel_m())
        want = stepping.restretched(p, head_m, mid, change, room)
        if want != p.stretch:
            p.restretch(now_s, want)

    def _turn_in_place(self, now_s: float, head_m: NDArray[np.float64]) -> None:
        """Face the user a little more this tick (the guard turns about the fighter's root)."""
        step = self._turn_towards(now_s, head_m, self.root_m, self.yaw_rad)
        if step == 0.0:
            return
        self.yaw_rad = locomotion.wrap_rad(self.yaw_rad + step)
        self.playing.yaw0_rad = self.playing.yaw1_rad = self.yaw_rad
        self._shown = None

    def _turn_towards(
        self, now_s: float, head_m: NDArray[np.float64], from_m: NDArray[np.float64], yaw_rad: float
    ) -> float:
        """This tick's turn (rad) of a facing ``yaw_rad`` at ``from_m`` towards the user: at
        most ``TURN_RAD_S``, none inside the dead band."""
        dt_s = min(max(now_s - self._turned_s, 0.0), 1.0 / 30.0)  # no jump after a pause
        self._turned_s = now_s
        err = locomotion.wrap_rad(locomotion.heading_to(from_m, head_m) - yaw_rad)
        if abs(err) <= TURN_DEADBAND_RAD:
            return 0.0
        return float(np.clip(err, -TURN_RAD_S * dt_s, TURN_RAD_S * dt_s))

    def place(self, root_m: NDArray[np.float64], yaw_rad: float, now_s: float) -> None:
        """Stand somewhere else at once (only before the fighter is seen to move)."""
        self.root_m, self.yaw_rad = np.array(root_m, dtype=np.float64), yaw_rad
        self.playing = self._start("guard", now_s, yaw_rad, fade=False)
        self._last_pose = None
        self._shown = None
        self._fade = None
        self._layer = None
        self.footing.reset()

    def back_to_guard(self, now_s: float) -> None:
        """Guard where it stands, cross-fading from the last pose shown (after a fault)."""
        self._layer = None
        self.playing = self._start("guard", now_s, self.yaw_rad)
        self.state = State.GUARD

    def defend(
        self, fit: choose.Fit, now_s: float, captured: CapturedDefence | None = None
    ) -> None:
        """Play a defence fitted to a strike (``defence.choose``) from where the fighter is:
        the library's clip ``fit.cover.clip``, or a ``captured`` defence (on this character,
        in the root frame it starts from, with its own planted feet). A captured defence
        starts from the guard's pose already and its approach is timed to the speed limit:
        only the small offset from the guard shown is faded out (a cross-fade would hold
        it back, then hurry it on)."""
        self._layer = None
        if captured is None:
            self.playing = self._start(fit.cover.clip, now_s, self.yaw_rad, kind="defence")
        else:
            m = captured.motion
            self.playing = Playing("defence", m, now_s, self.root_m.copy(), self.yaw_rad,
                                    self.yaw_rad)  # fmt: skip
            self._contacts[id(m)] = (m, captured.planted)
            self._fade_from_last(now_s, DEFENCE_FADE_S, self._unfaded_pose(now_s))
        offset = quat.apply(quat.yaw_rotation(self.yaw_rad), fit.offset_m)
        end_s = self.playing.motion.duration_s
        self._cover = Cover(now_s, fit.cover.fist, offset, fit.cover.cover_s, end_s)
        self.state = State.DEFENDING

    def block_stepping(
        self, fit: choose.Fit, now_s: float, captured: CapturedDefence | None = None
    ) -> None:
        """Raise a fitted block (fitted in ``facing_shown``'s frame) over the running step:
        its upper body only (``layering``), the legs stepping on; the library's clip or a
        ``captured`` one."""
        motion = captured.motion if captured is not None else self.clip_motion(fit.cover.clip)
        # The block is aimed at a point in the world: a hurried step would carry the arm off it
        # (stepping blocks held 8 of 12 punches at the hurried pace, 10 at the clip's).
        self.playing.set_rate(now_s, min(self.playing.rate, 1.0))
        self._layer = UpperLayer(motion, now_s, upper_body(self.character.skeleton))
        root, yaw = self.facing_shown(now_s)
        turn = quat.yaw_rotation(yaw)
        offset = quat.apply(turn, fit.offset_m)
        assert fit.cover.forearm_m is not None  # a block
        aim = root + quat.apply(turn, fit.cover.forearm_m + fit.offset_m)
        self._cover = Cover(
            now_s, fit.cover.fist, offset, fit.cover.cover_s, motion.duration_s, aim
        )
        self._shown = None

    def stepping(self) -> bool:
        return self.playing.kind == "step"

    def facing_shown(self, now_s: float) -> tuple[NDArray[np.float64], float]:
        """Where the body shown stands: ``(3,)`` the floor under its hips (m) and its
        facing (rad), the frame a defence is fitted in while the root is mid-step."""
        return self._shown_pose(now_s)[0] * [1.0, 0.0, 1.0], self.playing.yaw(now_s)

    def can_strike(self) -> str | None:
        """None if a strike may start now, else the reason it may not."""
        if self.state in (State.STRIKING, State.RETRACTING):
            return "a strike is already running"
        return None

    def start_strike(self, plan: StrikePlan, now_s: float, tick_s: float) -> None:
        """Play an adapted strike from here (the plan is in the current root frame).

        The start moves back by less than a tick so that a tick falls exactly on the
        contact frame: the frame streamed at contact shows the strike point on the target.
        """
        contact_s = plan.contact_frame * plan.motion.frame_time_s
        ticks = contact_s / tick_s
        # Rounding would put a whole-tick contact a tick late: snap within a microsecond.
        lead_s = (
            0.0 if abs(ticks - round(ticks)) * tick_s < 1e-6 else (ticks - np.floor(ticks)) * tick_s
        )
        start = now_s - float(lead_s)
        self._layer = None  # a block raised while stepping: the strike fades in from it
        self._fade_from_last(now_s, plan.blend_in_s)
        origin = self.root_m.copy()
        self.playing = Playing(
            "strike", plan.motion, start, origin, self.yaw_rad, self.yaw_rad, plan
        )
        self.state = State.STRIKING

    def swap_plan(self, plan: StrikePlan, now_s: float) -> None:
        """The running strike, re-adapted (same clip and timing) for the current character."""
        p = self.playing
        if p.kind == "strike" and p.plan is not None and plan.clip == p.plan.clip:
            self._fade_from_last(now_s, CHARACTER_FADE_S)
            self.playing = Playing(
                "strike",
                plan.motion,
                p.start_s,
                p.origin_m,
                p.yaw0_rad,
                p.yaw1_rad,
                plan,
                p.contact_done,
            )

    def to_root_frame(self, point_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """A world point in this fighter's root frame (floor under the pelvis, +Z facing)."""
        return quat.apply(
            quat.inv(quat.yaw_rotation(self.yaw_rad)), np.asarray(point_m) - self.root_m
        )

    def joint_world(self, joint: str, now_s: float) -> NDArray[np.float64]:
        """``(3,)`` world position of ``joint`` in the pose shown now, metres."""
        return self.joints_world(now_s)[self.character.skeleton.index(joint)]

    def joints_world(self, now_s: float) -> NDArray[np.float64]:
        """``(J, 3)`` world positions of every joint in the pose shown now, metres."""
        return self._joints_in(self.pose(now_s))

    def joint_shown(self, joint: str, now_s: float) -> NDArray[np.float64]:
        """``(3,)`` world position of ``joint`` in the pose last shown (or now), metres: for
        views between ticks, which must not move the feet on (``pose`` does)."""
        return self._joints_in(self._shown_pose(now_s))[self.character.skeleton.index(joint)]

    def _joints_in(self, pose: sampling.Pose) -> NDArray[np.float64]:
        return kinematics.pose_positions(self.character.skeleton, pose[0], pose[1])

    def _shown_pose(self, now_s: float) -> sampling.Pose:
        return self._last_pose if self._last_pose is not None else self.pose(now_s)

    def flinch(self, push_m: NDArray[np.float64], zone: str, now_s: float) -> None:
        """Hit at ``now_s`` on ``zone`` by a blow moving along ``push_m`` (world): the upper
        body gives way and recovers (``defence.react``)."""
        self._flinch = (now_s, np.asarray(push_m, dtype=np.float64), zone)
        self._shown = None

    def pose_root(self, now_s: float) -> sampling.Pose:
        """The pose last shown (or now), in this fighter's root frame."""
        root, lrot = self._shown_pose(now_s)
        lrot = lrot.copy()
        lrot[0] = quat.mul(quat.inv(quat.yaw_rotation(self.yaw_rad)), lrot[0])
        return self.to_root_frame(root), lrot

    def set_character(self, character: Character, now_s: float) -> None:
        """Change body at once; the pose cross-fades so the switch does not pop."""
        self._fade_from_last(now_s, CHARACTER_FADE_S)
        self.character = character
        self._layer = None
        self.generation = (self.generation + 1) % 65536
        p = self.playing
        if p.kind == "strike" and p.plan is not None:
            retarget = on_character(p.motion, self.library.actor, character)
            self.playing = Playing(
                "strike",
                retarget,
                p.start_s,
                p.origin_m,
                p.yaw0_rad,
                p.yaw1_rad,
                p.plan,
                p.contact_done,
            )
        else:
            name = "guard" if p.kind == "guard" else self._clip_name_of(p)
            if name is None:  # a captured defence is on the old body only: back to guard
                self.playing = Playing("guard", self.clip_motion("guard"), now_s,
                                        self.root_m.copy(), self.yaw_rad, self.yaw_rad)  # fmt: skip
                self.state, self._cover = State.GUARD, None
                return
            self.playing = Playing(p.kind, self.clip_motion(name), p.start_s, p.origin_m,
                                    p.yaw0_rad, p.yaw1_rad, rate=p.rate,
                                    stretch=p.stretch)  # fmt: skip

    def _clip_name_of(self, p: Playing) -> str | None:
        return next((k[0] for k, m in self._cache.items() if m is p.motion), None)

    # -- pose --------------------------------------------------------------------

    def pose(self, now_s: float) -> sampling.Pose:
        """World pose now: root position ``(3,)`` m and local rotations ``(J, 4)`` (root: world),
        planted feet held where they stand (``footing``)."""
        if self._shown is not None and self._shown[0] == now_s:
            return self._shown[1]
        p = self.playing
        pose = self.footing.apply(
            self.character.skeleton,
            self._clip_pose(now_s),
            self._planted(p, now_s),
            now_s,
            settle=p.kind == "guard",
            stretch=p.k(),
            swing_s=None if p.kind == "strike" else self._swing_s(p, now_s),
            lower_hips=p.kind in ("guard", "step"),
        )
        layered = self._layer is not None and now_s < self._layer.end_s
        if self._layer is not None:
            pose = self._layer.apply(pose, now_s)
            self._layer = self._layer if layered else None
        if (p.kind == "defence" or layered) and self._cover is not None:
            pose = self._cover.apply(self.character.skeleton, pose, now_s)
        self._last_pose = pose  # without the flinch: fades start from the clips' poses
        pose = self._flinched(pose, now_s)
        self._shown = (now_s, pose)
        return pose

    def _flinched(self, pose: sampling.Pose, now_s: float) -> sampling.Pose:
        if self._flinch is None:
            return pose
        t0, push, zone = self._flinch
        if now_s - t0 >= react.RISE_S + react.RECOVER_S:
            self._flinch = None
            return pose
        names = self.character.skeleton.names
        return pose[0], react.flinch(names, pose[1], push, zone, now_s - t0)

    def planted(self, now_s: float) -> NDArray[np.float64]:
        """``(2,)`` whether the playing clip has the left and right foot planted now."""
        return self._planted(self.playing, now_s)

    def _swing_s(self, p: Playing, now_s: float) -> NDArray[np.float64] | None:
        """``(2,)`` seconds until the clip plants each foot (None for the looping guard)."""
        if p.kind == "guard":
            return None
        return footing.until_planted(self._flags(p), p.t(now_s), p.motion.frame_time_s) / p.rate

    def _flags(self, p: Playing) -> NDArray[np.bool_]:
        """``(F, 2)`` the playing clip's planted feet (``footing.contacts``), cached."""
        key = id(p.motion)
        if key not in self._contacts or self._contacts[key][0] is not p.motion:
            if len(self._contacts) > 64:
                self._contacts.clear()
            self._contacts[key] = (p.motion, footing.contacts(p.motion))
        return self._contacts[key][1]

    def _planted(self, p: Playing, now_s: float) -> NDArray[np.float64]:
        flags = self._flags(p)
        return footing.planted_at(flags, p.t(now_s), p.motion.frame_time_s, p.kind == "guard")

    def _clip_pose(self, now_s: float) -> sampling.Pose:
        """The playing clip's pose now, cross-faded from the last one shown."""
        pose = self._unfaded_pose(now_s)
        if self._fade is not None:
            skel = self.character.skeleton
            if self._upper is None or self._upper[0] != self.character.name:
                self._upper = (self.character.name, upper_body(skel))
            pose, done = self._fade.apply(pose, now_s, skel, self._upper[1])
            if done:
                self._fade = None
        return pose

    def _unfaded_pose(self, now_s: float) -> sampling.Pose:
        """The playing clip's own pose now, in the world."""
        p = self.playing
        root, lrot = sampling.at_time(p.motion, p.t(now_s), loop=p.kind == "guard")
        r = quat.yaw_rotation(p.yaw(now_s))
        lrot = lrot.copy()
        lrot[0] = quat.mul(r, lrot[0])
        world = p.origin_m + quat.apply(
            r if p.kind != "step" else quat.yaw_rotation(p.yaw0_rad), root * [p.k(), 0, p.k()]
        )
        world[1] = root[1]
        return world, lrot
