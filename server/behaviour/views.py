"""What the world looks like from outside: the streamed frame and the JSON state.

Read-only views of a ``World``; building them changes nothing in it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sparring.protocol import frame as wire
from sparring.server.behaviour.fighter import State
from sparring.server.motion import quat

if TYPE_CHECKING:
    from sparring.server.behaviour.world import World

#: The joint whose origin is a fighter's ``head_m`` in the state: the top of the neck, at
#: about the jaw's height, where a punch at the head is aimed.
HEAD_JOINT = "Head"

STATE_CODE = {
    State.GUARD: wire.FighterState.GUARD,
    State.MOVING: wire.FighterState.MOVING,
    State.STRIKING: wire.FighterState.STRIKING,
    State.RETRACTING: wire.FighterState.RETRACTING,
    State.HOLDING: wire.FighterState.HOLDING,
    State.DEFENDING: wire.FighterState.DEFENDING,
}


def frame(world: World, now_s: float) -> wire.Frame:
    """The binary frame of this tick: every fighter's pose, the head, the frozen target."""
    head = world.tracker.state(now_s)
    fighters = tuple(
        wire.FighterFrame(fid, STATE_CODE[f.state], f.generation, *f.pose(now_s))
        for fid, f in world.fighters.items()
    )
    return wire.Frame(
        world.frame_id,
        now_s,
        tracking=wire.TrackingStatus.OK if head.tracking == "ok" else wire.TrackingStatus.LOST,
        head_valid=head.pos_m is not None,
        head_position_m=head.pos_m if head.pos_m is not None else np.zeros(3),
        head_rotation=head.quat if head.quat is not None else quat.identity(),
        target_valid=world.target_m is not None,
        target_position_m=world.target_m if world.target_m is not None else np.zeros(3),
        fighters=fighters,
    )


def _vec(v: NDArray[np.float64] | None) -> list[float] | None:
    return None if v is None else [float(x) for x in v]


def snapshot(world: World, now_s: float) -> dict[str, Any]:
    """The state as ``GET /api/state`` shows it (JSON-ready)."""
    head = world.tracker.state(now_s)
    fighters, spar = [], world.partner.spar
    for fid, f in world.fighters.items():
        distance = None
        if head.pos_m is not None:
            distance = float(np.hypot(*(head.pos_m - f.root_m)[[0, 2]]))
        fighters.append({
            "id": fid, "state": f.state.value, "character": f.character.name,
            "generation": f.generation, "root_m": _vec(f.root_m), "yaw_rad": f.yaw_rad,
            "distance_m": distance, "height_m": f.character.height_m,
            "preparing": world.preparing(fid), "head_m": _vec(f.joint_shown(HEAD_JOINT, now_s)),
            "spar": spar.summary(fid),
        })  # fmt: skip
    return {
        "server_time_s": now_s, "frame_id": world.frame_id, "tracking": head.tracking,
        "head_m": _vec(head.pos_m), "target_m": _vec(world.target_m), "fighters": fighters,
        "last_strike": world.last_strike, "characters": sorted(world.characters),
        "tracker_rejects": dict(world.tracker.rejected), "bodies": bodies(world, now_s),
        "autonomous": world.partner.autonomous,
    }  # fmt: skip


def bodies(world: World, now_s: float) -> dict[str, Any]:
    """Every tracked body by role ("head", "hand_left", ...), once it has been seen."""
    tracked = {"head": world.tracker.state(now_s), **world.partner.limbs.state(now_s)}
    return {
        name: {
            "pos_m": _vec(s.pos_m), "quat": _vec(s.quat), "tracking": s.tracking,
            "age_s": None if s.last_s is None else max(0.0, now_s - s.last_s),
        }
        for name, s in tracked.items()
        if s.pos_m is not None
    }  # fmt: skip
