"""`sparring bench follow`: the fighter following the synthetic user, read as a body (issue 12).

A world (no server, no clock: simulated time at 60 Hz) plays each character for a minute
against ``clients.tracker_replay.synthetic`` (walking, circling, dodging, crouching), and
against a recorded user backing off and coming back (``backing``: the head of ACCAD's
captured retreat and advance, stitched into a loop), with an order every 2.5 s, its
strikes from the built-in library or from a database built from
a capture folder. What the world streamed is read as a body (``server.quality``): foot
skating per contact (p99 and worst), the lowest joint, the fastest joint and the pelvis,
knee and elbow flips; and against the user, the share of the time the fighter is not
striking that the user is inside its striking band and within 20 degrees of its facing.
The report gets the table, the floor paths of one character and the user, and a filmstrip
of the session's fastest turn, seen from above.
"""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from sparring.bench.live import library, planner
from sparring.clients.tracker_replay import synthetic
from sparring.server import config
from sparring.server.behaviour import locomotion
from sparring.server.behaviour.fighter import State
from sparring.server.behaviour.planning import run_now
from sparring.server.behaviour.strike import Planner, make_planner
from sparring.server.behaviour.world import World
from sparring.server.input.samples import PoseSample
from sparring.server.motion import characters, kinematics
from sparring.server.motion.motion import Motion
from sparring.server.quality import figures

F64 = NDArray[np.float64]
DT_S = 1 / 60
Q = np.array([0.0, 0.0, 0.0, 1.0])
ORDERS = ("punch-left", "kick-right", "punch-right", "kick-left")
ORDER_EVERY = 150  # ticks: an order every 2.5 s
SETTLE_S = 3.0  # the first approach from 2 m is not counted in the shares
#: The team's shared captures, beside the checkout (as the tests find them).
DEFAULT_MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap"


@dataclass(frozen=True)
class Settings:
    seconds: float = 60.0
    characters: tuple[str, ...] | None = None  # None: every character
    databases: tuple[str, ...] = ("builtin", "accad-male2")  # or a folder under mocap
    users: tuple[str, ...] = ("synthetic", "backing")  # the backing user on the built-in only

Head = Callable[[float], F64]


def synthetic_head(t_s: float) -> F64:
    return np.asarray(synthetic.head_pose(t_s)[0])


def backing(mocap: Path, start_m: tuple[float, float] = (0.0, -0.05)) -> Head:
    """A recorded user who backs off and comes back: the head of ACCAD's Male2 retreat
    (its first 3.5 s, about 1.2 m) then of its advance (cut once it is back), looped, from
    ``start_m`` (x, z) on the floor, backing towards -Z: away from a fighter placed towards
    the room's centre (+Z of a user just short of it). Real capture at 30 Hz, its sway and
    bob kept; the head as a tracker would give it, interpolated linearly."""
    from sparring.server.quality import figures as fig

    def head_of(name: str) -> tuple[F64, float]:
        m = fig.read(mocap / "accad-male2" / f"{name}.bvh")
        return kinematics.positions(m)[:, m.skeleton.index("Head")], m.frame_time_s

    back, dt = head_of("Male2_E5_Retreat")
    ahead, _ = head_of("Male2_E3_Advance")
    back = back[: round(3.5 / dt)] - back[0] * [1, 0, 1]
    ahead = ahead - ahead[0] * [1, 0, 1]
    home = int(np.argmax(ahead[:, 2] >= -back[-1, 2]))  # back where it started
    loop = np.concatenate([back, ahead[1 : home + 1] + back[-1] * [1, 0, 1]])
    loop -= np.linspace(0.0, 1.0, len(loop))[:, None] * (loop[-1] - loop[0])  # closed
    t = np.arange(len(loop)) * dt
    period = t[-1]

    def head(t_s: float) -> F64:
        u = float(np.mod(t_s, period))
        pos = np.array([np.interp(u, t, loop[:, k]) for k in range(3)])
        return np.asarray(pos + np.array([start_m[0], 0.0, start_m[1]]))

    return head


@dataclass(frozen=True, eq=False)
class Session:
    """What the world played: the whole session as one motion at the tick rate; per tick
    ``(F, 2)`` whether the playing clip had each foot planted, the angle (rad) between the
    facing shown and the user, and the user's floor distance from the hips (m) (both NaN
    while striking), the user's head ``(F, 3)`` and the facing shown (rad)."""

    motion: Motion
    planted: NDArray[np.bool_]
    off_rad: F64
    away_m: F64
    head_m: F64
    yaw_rad: F64


def session(
    name: str, seconds: float = 60.0, plan: Planner | None = None, user: Head = synthetic_head
) -> Session:
    """Character ``name`` following ``user`` (the head at a time) for ``seconds``."""
    cfg = config.load(None, {"record_dir": "", "fighters": [{"id": 0, "character": name}]},
                      environ={})  # fmt: skip
    run = functools.partial(run_now, plan or planner())
    world = World(cfg, library(), characters.library(), run, 0.0)
    f, rows = world.fighters[0], []
    for k in range(int(seconds / DT_S)):
        t = k * DT_S
        head = user(t)
        world.offer_sample(PoseSample("head", t, head, Q, "osc"))
        if k and k % ORDER_EVERY == 0:
            world.order(ORDERS[(k // ORDER_EVERY) % len(ORDERS)], t, 0)
        world.tick(t)
        root, lrot = f.pose(t)
        p = f.playing  # the facing shown (a step's turns as it goes), from the hips
        yaw = p.yaw(t) if p.kind == "step" else f.yaw_rad
        err = abs(locomotion.wrap_rad(locomotion.heading_to(root, head) - yaw))
        striking = f.state in (State.STRIKING, State.RETRACTING)
        away = float(np.hypot(*(head - root)[[0, 2]]))
        rows.append((root, lrot, f.planted(t), np.nan if striking else err,
                     np.nan if striking else away, head, yaw))  # fmt: skip
    cols = list(zip(*rows, strict=True))
    motion = Motion.from_root(f.character.skeleton, np.array(cols[0]), np.array(cols[1]), DT_S)
    return Session(motion, np.array(cols[2], dtype=bool), *(np.array(c) for c in cols[3:]))


def shares(s: Session, height_m: float) -> tuple[float, float]:
    """(in the band, facing within 20 degrees): shares of the ticks after the first
    approach that the fighter is not striking."""
    k = int(SETTLE_S / DT_S)
    away, off = s.away_m[k:], s.off_rad[k:]
    near, far = locomotion.band_m(height_m)
    away, off = away[~np.isnan(away)], off[~np.isnan(off)]
    return float(np.mean((away >= near) & (away <= far))), float(np.mean(off < np.deg2rad(20)))


def measure(s: Session, height_m: float) -> dict[str, Any]:
    q = figures.measure_motion(s.motion)
    band, facing = shares(s, height_m)
    return {
        "in_band": band, "facing": facing, "skating_p99_m": q.skating_p99_m,
        "skating_worst_m": q.worst_skating_m, "lowest_joint_m": q.lowest_joint_m,
        "peak_joint_m_s": q.peak_joint_speed_m_s, "fastest_joint": q.fastest_joint,
        "root_m_s": q.root_speed_m_s, "flips": q.n_flips, "contacts": sum(q.contacts),
    }  # fmt: skip


def database_planner(folder: Path, tmp: Path) -> Planner:
    """A planner on a database built (``sparring db build``'s way) from a capture folder,
    its file in ``tmp``."""
    from sparring.server.search import build, dbfile, sources

    clips, height = sources.from_folder(folder)
    path = tmp / f"{folder.name}.sdb"
    dbfile.save(build.build(clips, height), path)
    cfg = config.load(None, {"record_dir": "", "database": str(path),
                             "motions_dir": str(folder)}, environ={})  # fmt: skip
    return make_planner(cfg)


def run(s: Settings, mocap: Path, out: Path) -> dict[str, Any]:
    """Every (database, character) session's figures; draws the floor paths and the turn
    filmstrip of the first database's first character into ``out``."""
    names = s.characters or tuple(sorted(characters.library()))
    rows: list[dict[str, Any]] = []
    pngs: dict[str, str] = {}
    users = {"synthetic": synthetic_head, "backing": backing(mocap)}
    for db in s.databases:
        with tempfile.TemporaryDirectory() as tmp:
            plan = planner() if db == "builtin" else database_planner(mocap / db, Path(tmp))
            for u in s.users if db == "builtin" else s.users[:1]:
                rows += _sessions(db, u, users[u], names, s.seconds, plan, out, pngs)
    return {"settings": {"seconds": s.seconds, "databases": list(s.databases),
                         "users": list(s.users)}, "rows": rows, "pngs": pngs}  # fmt: skip


def _sessions(db: str, u: str, user: Head, names: tuple[str, ...], seconds: float,
              plan: Planner, out: Path, pngs: dict[str, str]) -> list[dict[str, Any]]:  # fmt: skip
    """One database's rows with one user; the run's first session draws ``pngs``."""
    lib, rows = characters.library(), []
    for name in names:
        got = session(name, seconds, plan, user)
        row = {"database": db, "user": u, "character": name}
        rows.append(row | measure(got, lib[name].height_m))
        if not pngs:
            pngs["paths"] = paths_png(got, name, out / "following_paths.png")
            pngs["turn"] = turn_png(got, name, out / "following_turn.png")
    return rows


def paths_png(s: Session, name: str, path: Path) -> str:
    """The user's and the fighter's floor paths (seen from above), dots every 5 s."""
    hips = s.motion.root_pos_m
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.plot(s.head_m[:, 0], s.head_m[:, 2], color="tab:red", lw=1.0, label="user's head")
    ax.plot(hips[:, 0], hips[:, 2], color="tab:blue", lw=1.0, label=f"{name}'s hips")
    every = round(5.0 / DT_S)
    for k in range(0, len(hips), every):
        ax.plot(*s.head_m[k, [0, 2]], "o", color="tab:red", ms=3)
        ax.plot(*hips[k, [0, 2]], "o", color="tab:blue", ms=3)
        ax.plot([s.head_m[k, 0], hips[k, 0]], [s.head_m[k, 2], hips[k, 2]], color="grey", lw=0.4)
        ax.annotate(f"{k * DT_S:.0f} s", (hips[k, 0], hips[k, 2]), fontsize=6, color="tab:blue")
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Z (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Floor paths over {len(hips) * DT_S:.0f} s (grey: the pair every 5 s)",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


def fastest_turn(s: Session, window_s: float = 1.0) -> int:
    """First tick of the ``window_s``, with no strike in it, in which the facing shown
    turned most."""
    n = round(window_s / DT_S)
    yaw = np.unwrap(s.yaw_rad)
    turned = np.abs(yaw[n:] - yaw[:-n])
    striking = np.convolve(np.isnan(s.off_rad).astype(float), np.ones(n + 1), "valid") > 0
    turned[striking[: turned.size]] = 0.0
    turned[: int(SETTLE_S / DT_S)] = 0.0
    return int(np.argmax(turned))


def turn_png(s: Session, name: str, path: Path, frames: int = 6) -> str:
    """The session's fastest turn: the body from above, ``frames`` frames over one second,
    the user's head a red star; the balls of the feet ringed (planted: filled)."""
    from sparring.bench.filmstrip import draw_bones
    from sparring.server.motion import legs

    k0 = fastest_turn(s)
    ks = np.linspace(k0, k0 + round(1.0 / DT_S), frames).round().astype(int)
    skel = s.motion.skeleton
    gpos = kinematics.positions(s.motion)
    balls = legs.leg_joints(skel)[:, 3]
    centre = gpos[ks, 0][:, [0, 2]].mean(axis=0)
    fig, row = plt.subplots(1, frames, figsize=(2.4 * frames, 2.8), sharey=True)
    for ax, k in zip(row, ks, strict=True):
        draw_bones(ax, gpos[k], skel.parents, skel.names, (0, 2))
        for side in range(2):
            fill = "black" if s.planted[k, side] else "none"
            ax.plot(*gpos[k, balls[side]][[0, 2]], "o", ms=8, mfc=fill, mec="black", zorder=4)
        ax.plot(*s.head_m[k, [0, 2]], "*", color="red", ms=12, mec="black", zorder=5)
        hips, yaw = gpos[k, 0], s.yaw_rad[k]  # the facing shown, as an arrow from the hips
        ax.annotate("", (hips[0] + 0.5 * np.sin(yaw), hips[2] + 0.5 * np.cos(yaw)),
                    (hips[0], hips[2]), arrowprops={"arrowstyle": "->", "color": "green"})
        ax.set_xlim(centre[0] - 1.1, centre[0] + 1.1)
        ax.set_ylim(centre[1] - 1.1, centre[1] + 1.1)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=6)
        ax.set_title(f"{k * DT_S:.2f} s, facing {np.degrees(s.yaw_rad[k]):.0f} deg", fontsize=8)
    fig.suptitle(f"{name}: the fastest turn of the session (no strike in it), from above "
                 "(X right, Z up); green: the facing; feet filled while planted",
                 fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


def table(r: dict[str, Any]) -> str:
    """The figures as text, one line per database and character."""
    head = (f"{'database':12s} {'user':9s} {'character':9s} {'band':>5s} {'facing':>6s} "
            f"{'skate p99':>9s} {'worst':>6s} {'lowest':>7s} {'peak':>9s} {'pelvis':>8s} "
            f"{'flips':>5s}")  # fmt: skip
    lines = [head]
    for w in r["rows"]:
        lines.append(
            f"{w['database']:12s} {w.get('user', 'synthetic'):9s} {w['character']:9s} "
            f"{w['in_band']:5.2f} {w['facing']:6.2f} "
            f"{w['skating_p99_m'] * 100:6.2f} cm {w['skating_worst_m'] * 100:3.2f} cm "
            f"{w['lowest_joint_m'] * 100:4.1f} cm {w['peak_joint_m_s']:5.1f} m/s "
            f"{w['root_m_s']:4.2f} m/s {w['flips']:5d}"
        )
    lines.append("targets (issue 12): band and facing >= 0.90, skating p99 <= 1 cm and worst <= 2 "
                 "cm, lowest >= -1 cm, peak <= 15 m/s, pelvis <= 4 m/s, no flips")  # fmt: skip
    return "\n".join(lines)
