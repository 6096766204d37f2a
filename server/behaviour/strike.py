"""Strike planning: the paper's search (3.2) then adaptation (3.3), for one order.

``Planner.plan`` runs in the strike-planning worker thread. It takes the fighter's
pose at the moment of the order (in its root frame: on the floor under the pelvis,
+Z the way it faces), the frozen target in that frame, and the current character;
it searches the database for the clip and start frame, turns and shifts the clip
onto the current posture as the search says, adapts it onto the character with the
support foot planted where the fighter's foot is and the strike point on the target
at contact, and hands back a ``StrikePlan`` ready to play.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.adapt import body as bd
from sparring.server.adapt import fallback, feet, pipeline
from sparring.server.adapt import representation as rp
from sparring.server.adapt.offline import Clip
from sparring.server.behaviour import captured, shown
from sparring.server.config import Config
from sparring.server.motion import joint_map, kinematics
from sparring.server.motion.characters import Character
from sparring.server.motion.motion import Motion
from sparring.server.motion.sampling import Pose
from sparring.server.motion.skeleton import Skeleton
from sparring.server.quality import strike as quality_strike
from sparring.server.quality.roles import Roles
from sparring.server.quality.roles import from_joint_map as roles_of
from sparring.server.search import features, query
from sparring.server.search.database import Database

BLEND_IN_S = shown.MIN_S


@dataclass(frozen=True, eq=False)
class StrikePlan:
    """An adapted strike, ready to play.

    motion: on the character's skeleton, in the fighter's root frame at the moment
    the strike starts (root over the origin, facing +Z). target_root_m: ``(3,)`` the
    frozen target in that frame. contact_frame indexes ``motion``.
    """

    order: str
    clip: str
    motion: Motion
    contact_frame: int
    effector_joint: str
    target_root_m: NDArray[np.float64]
    predicted_error_m: float
    reachable: bool
    search_ms: float
    adapt_ms: float
    source_start: int  # the clip frame the motion starts at
    source_contact: int  # the clip's contact frame
    align_yaw_rad: float  # the search's alignment of the clip to the posture
    align_translation_m: NDArray[np.float64]
    blend_in_s: float = BLEND_IN_S
    rejected: tuple[fallback.Rejected, ...] = ()  # better-ranked clips that missed a target


@dataclass(frozen=True)
class _Chosen:
    clip: Clip
    name: str
    index: int  # the clip's database index (-1: not searched for)
    start: int
    contact: int
    search_ms: float
    yaw_rad: float
    shift_m: NDArray[np.float64]


class Planner:
    """Search + adaptation over one database (thread-confined caches; one worker thread)."""

    def __init__(
        self,
        db: Database,
        load_clip: Callable[[str], Clip],
        search: query.SearchConfig | None = None,
        load_motion: Callable[[str], Motion] | None = None,
        tick_hz: float = 60.0,
    ) -> None:
        """``load_clip``: a database clip by name (with its annotated support foot);
        ``load_motion``: its capture as read (None: no captured defences are played);
        ``tick_hz``: the world's tick rate, at which a plan is judged as it will be seen."""
        self.db = db
        self._load_clip = load_clip
        self._load_motion = load_motion
        self.search_config = search or query.SearchConfig()
        self.tick_hz = tick_hz
        self._clips: dict[str, Clip] = {}
        self._bodies: dict[str, bd.Body] = {}
        self._defences: dict[str, tuple[captured.CapturedDefence, ...]] = {}
        self._role_cache: dict[str, Roles] = {}
        self._lock = threading.Lock()

    def clip(self, name: str) -> Clip:
        """Database clip ``name``, loaded on first use (``sparring serve`` loads all at start)."""
        with self._lock:
            if name not in self._clips:
                self._clips[name] = self._load_clip(name)
            return self._clips[name]

    def defences(self, character: Character) -> tuple[captured.CapturedDefence, ...]:
        """The database's defence clips adapted onto ``character`` (``captured``), once per
        character; none without ``load_motion`` or defence clips."""
        with self._lock:
            done = self._defences.get(character.name)
        if done is None:
            load = self._load_motion
            done = () if load is None else captured.defences_on(self.db, load, character)
            with self._lock:
                self._defences[character.name] = done
        return done

    def _body(self, character: Character) -> bd.Body:
        with self._lock:
            if character.name not in self._bodies:
                self._bodies[character.name] = bd.body_of(character.skeleton)
            return self._bodies[character.name]

    def plan(
        self,
        order: str,
        target_root_m: NDArray[np.float64],
        pose_root: Pose,
        character: Character,
    ) -> StrikePlan:
        """Plan ``order`` at ``target_root_m`` from ``pose_root`` (root (3,), lrot (J, 4)):
        the search's best clip, or its next while one's strike misses a motion-quality
        target (``adapt.fallback``). Raises ``fallback.RefusedError`` when none meets them."""
        start_m = _joint_positions(character.skeleton, pose_root)
        start_feet = feet.toe_bases(start_m)
        searched_ms = [0.0]

        def attempt(exclude: frozenset[int]) -> fallback.Attempt[StrikePlan]:
            chosen = self._choose(order, target_root_m, pose_root, character, exclude)
            searched_ms[0] += chosen.search_ms
            plan, facts = self._adapt(order, target_root_m, start_feet, character, chosen)
            plan, misses = self._judged(plan, facts, pose_root, start_m, character)
            return fallback.Attempt(chosen.index, chosen.name, plan, misses)

        n_clips = len(query.clips_of(self.db, order))
        best, rejected = fallback.first_believable(order, n_clips, attempt)
        return dataclasses.replace(best.result, search_ms=searched_ms[0], rejected=rejected)

    def _judged(
        self, plan: StrikePlan, facts: quality_strike.Facts, pose_root: Pose,
        start_m: NDArray[np.float64], character: Character,
    ) -> tuple[StrikePlan, list[str]]:  # fmt: skip
        """The plan with its fade's length (``shown.blend_in_s``), and the targets it
        misses as the world will show it: faded in from ``pose_root`` (joints
        ``start_m``), sampled at the tick rate, its feet held."""
        m = plan.motion
        lead_s = plan.contact_frame * m.frame_time_s
        fade_s = shown.blend_in_s(start_m, shown.first_positions(m), lead_s)
        roles = self._roles(character)
        values = shown.figures_as_seen(m, pose_root, fade_s, self.tick_hz, roles, facts)
        return dataclasses.replace(plan, blend_in_s=fade_s), quality_strike.misses(
            values, plan.reachable
        )

    def warm_up(self, character: Character, pose_root: Pose) -> None:
        """Run every order once (caches, lazy tables), so the first real order is fast."""
        target = np.array([0.0, 0.88, 0.36]) * character.height_m  # a head in striking range
        for order in ("kick-left", "kick-right", "punch-left", "punch-right"):
            with contextlib.suppress(fallback.RefusedError):  # warmed all the same
                self.plan(order, target, pose_root, character)

    def replan(self, plan: StrikePlan, character: Character) -> StrikePlan:
        """The same clip, alignment and target on another character (a switch mid-strike)."""
        clip = self.clip(plan.clip).moved(plan.align_yaw_rad, plan.align_translation_m)
        chosen = _Chosen(
            clip,
            plan.clip,
            -1,
            plan.source_start,
            plan.source_contact,
            0.0,
            plan.align_yaw_rad,
            plan.align_translation_m,
        )
        # The new body's feet go where its own proportions put them: the switch cross-fades.
        # The strike is under way: it goes on with its clip, judged or not.
        return self._adapt(plan.order, plan.target_root_m, None, character, chosen)[0]

    def _roles(self, character: Character) -> Roles:
        with self._lock:
            if character.name not in self._role_cache:
                jm = joint_map.detect(character.skeleton)
                self._role_cache[character.name] = roles_of(jm)
            return self._role_cache[character.name]

    def _choose(
        self,
        order: str,
        target: NDArray[np.float64],
        pose_root: Pose,
        character: Character,
        exclude: frozenset[int] = frozenset(),
    ) -> _Chosen:
        t0 = time.perf_counter()
        res = query.search(
            self.db,
            order,
            target,
            _posture(pose_root, character),
            character.height_m,
            self.search_config,
            exclude,
        )
        search_ms = (time.perf_counter() - t0) * 1e3
        shift = np.asarray(res.align_translation_m, dtype=np.float64)
        clip = self.clip(res.clip).moved(res.align_yaw_rad, shift)
        return _Chosen(
            clip,
            res.clip,
            res.clip_index,
            res.start_frame,
            res.contact_frame,
            search_ms,
            res.align_yaw_rad,
            shift,
        )

    def _adapt(
        self,
        order: str,
        target: NDArray[np.float64],
        start_feet: NDArray[np.float64] | None,
        character: Character,
        chosen: _Chosen,
    ) -> tuple[StrikePlan, quality_strike.Facts]:
        """The plan, and the facts its motion is judged with (``quality.strike``)."""
        t0 = time.perf_counter()
        clip, start, contact = chosen.clip, chosen.start, chosen.contact
        planted = clip.planted()
        support = pipeline.support_side(order, planted, start, contact, clip.support)
        begin = pipeline.strike_begin(planted, support, start, contact, clip.frame_time_s)
        end = pipeline.strike_end(len(clip.gpos_m), begin, contact, clip.frame_time_s)
        rep = rp.encode_clip(clip.gpos_m[begin:end], clip.grot[begin:end], clip.body)
        skel = character.skeleton
        s = pipeline.adapt(
            rep,
            planted[begin:end],
            self._body(character),
            order,
            target,
            contact - begin,
            start_feet,
            support,
        )
        motion = Motion.from_root(skel, s.lpos_m[:, 0], s.lrot, clip.frame_time_s)
        adapt_ms = (time.perf_counter() - t0) * 1e3
        held = s.held_support(support)
        reachable = bool(np.asarray(s.reachable).reshape(-1)[0])
        facts = quality_strike.Facts(
            support, held, skel.index(character.strike_joint(order)), contact - begin,
            np.asarray(target, dtype=np.float64), reachable,
        )  # fmt: skip
        return StrikePlan(
            order,
            chosen.name,
            motion,
            contact - begin,
            character.strike_joint(order),
            np.asarray(target, dtype=np.float64),
            float(np.asarray(s.residual_m).reshape(-1)[0]),
            reachable,
            chosen.search_ms,
            adapt_ms,
            begin,
            contact,
            chosen.yaw_rad,
            chosen.shift_m,
            min(BLEND_IN_S, shown.LEAD_SHARE * (contact - begin) * clip.frame_time_s),
        ), facts


def _joint_positions(skel: Skeleton, pose_root: Pose) -> NDArray[np.float64]:
    return kinematics.pose_positions(skel, pose_root[0], pose_root[1])


def _posture(pose_root: Pose, character: Character) -> NDArray[np.float64]:
    skel = character.skeleton
    lpos = kinematics.pose_lpos(skel, pose_root[0])
    return features.posture(skel, pose_root[1], lpos, character.height_m)


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """One job for a planner, picklable so it can cross to a planning process.

    kind: ``"plan"`` (order, target_root_m, pose_root, character), ``"replan"`` (plan,
    character), ``"warm_up"`` (character, pose_root) or ``"defences"`` (character: its
    result is ``Planner.defences``).
    """

    kind: str
    character: Character
    order: str = ""
    target_root_m: NDArray[np.float64] | None = None
    pose_root: Pose | None = None
    plan: StrikePlan | None = None

    def run(self, planner: Planner) -> StrikePlan | tuple[captured.CapturedDefence, ...] | None:
        """Carry the job out on ``planner`` (in whichever thread or process holds it)."""
        if self.kind == "defences":
            return planner.defences(self.character)
        if self.kind == "plan":
            assert self.target_root_m is not None and self.pose_root is not None
            return planner.plan(self.order, self.target_root_m, self.pose_root, self.character)
        if self.kind == "replan":
            assert self.plan is not None
            return planner.replan(self.plan, self.character)
        if self.kind == "warm_up":
            assert self.pose_root is not None
            planner.warm_up(self.character, self.pose_root)
            return None
        raise ValueError(f"unknown planning job {self.kind!r}")


def builtin_planner(search: query.SearchConfig | None = None, tick_hz: float = 60.0) -> Planner:
    """A planner over a database built in memory from the built-in library."""
    from sparring.server.adapt import offline
    from sparring.server.search import build, sources

    clips, actor_height_m = sources.from_library()
    db = build.build(clips, actor_height_m)
    return Planner(db, lambda name: offline.load_clip(name, None), search, tick_hz=tick_hz)


def make_planner(cfg: Config) -> Planner:
    """The planner ``cfg`` asks for: the built-in library, or a database file with the
    clips it holds (checked against ``motions_dir`` when one is given)."""
    from sparring.server.adapt import offline
    from sparring.server.search import dbfile

    search = query.SearchConfig(w_q=cfg.search.w_posture, w_c=cfg.search.w_constraint)
    if cfg.database is None:
        return builtin_planner(search, cfg.rate_hz)
    loaded = dbfile.load_with_clips(cfg.database, cfg.motions_dir)

    def load(name: str) -> Clip:
        return offline.supported_clip(loaded.motions[name], loaded.support_joints[name])

    return Planner(loaded.db, load, search, loaded.motions.__getitem__, cfg.rate_hz)
