"""`sparring-replay`: send a recorded or synthetic track to a Sparring server.

``--synthetic user`` (the default without ``--file``) is a head walking about the room;
``--synthetic attacker`` a user with head and both hands who punches at the fighter's
head, read from the server's ``/api/state`` (``attacker``, ``attack_run``).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
from collections.abc import Callable, Coroutine, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from sparring.clients.tracker_replay import attack_run, attacker, sender, synthetic, tracks
from sparring.clients.tracker_replay.fighter_place import DEFAULT_FIGHTER_AT, FighterPlace

logger = logging.getLogger(__name__)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sparring-replay", description=__doc__)
    p.add_argument("--host", default="127.0.0.1", help="server address (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="UDP port (default: 9000 for OSC, 5000 for DTrack)")
    p.add_argument("--format", choices=("osc", "dtrack"), default="osc")
    p.add_argument("--rate-hz", type=float, default=120.0, help="samples per second (30-300)")
    p.add_argument("--file", help="a recorded track (.csv or .jsonl); default: the synthetic user")
    p.add_argument("--loop", action="store_true", help="replay a recorded file forever")
    p.add_argument("--duration-s", type=float, help="stop after this long (default: forever)")
    p.add_argument("--body", default="head", help="OSC body name (default head)")
    p.add_argument("--dtrack-id", type=int, default=0, help="DTrack body id (default 0)")
    p.add_argument("--synthetic", choices=("user", "attacker"), default="user")
    a = p.add_argument_group("the synthetic attacker (--synthetic attacker)")
    a.add_argument("--seed", type=int, default=0, help="the punch schedule's seed (default 0)")
    a.add_argument("--punch-speed-m-s", type=float, help="every punch's peak speed (default: 4-10)")
    a.add_argument(
        "--server-http",
        metavar="URL",
        help="the server's web address (default http://HOST:8000; '': do not ask)",
    )
    a.add_argument(
        "--fighter-at",
        type=_floats(3),
        default=DEFAULT_FIGHTER_AT,
        metavar="X,Y,Z",
        help="the head to aim at while the state cannot be read (default 0,1.45,0.4)",
    )
    a.add_argument(
        "--attacker-at",
        type=_floats(2),
        default=attacker.Settings.place_m,
        metavar="X,Z",
        help="where the attacker stands on the floor (default 0,-0.4)",
    )
    a.add_argument("--reach-m", type=float, default=attacker.REACH_M, help="shoulder to fist")
    a.add_argument(
        "--range-m",
        type=float,
        help="keep this distance from the guard fists to the fighter's head, stepping between"
        " punches (default: stand at --attacker-at)",
    )
    a.add_argument("--truth", help="write each punch's ground truth to this JSONL file")
    a.add_argument(
        "--dtrack-ids",
        type=body_ids,
        default=body_ids("head=0,hand_left=1,hand_right=2"),
        metavar="BODY=ID,...",
        help="DTrack ids (default head=0,hand_left=1,hand_right=2)",
    )
    return p


def _floats(n: int) -> Callable[[str], tuple[float, ...]]:
    def numbers(text: str) -> tuple[float, ...]:
        values = tuple(float(v) for v in text.split(","))
        if len(values) != n:
            raise ValueError(text)
        return values

    numbers.__name__ = f"{n} numbers"  # argparse names the type in its error
    return numbers


def body_ids(text: str) -> dict[str, int]:
    """``head=0,hand_left=1,hand_right=2`` -> a DTrack id for each of the attacker's bodies."""
    ids = dict(item.split("=", 1) for item in text.split(","))
    if set(ids) != set(attacker.BODIES):
        raise ValueError(text)
    return {body: int(i) for body, i in ids.items()}


def pose_source(args: argparse.Namespace) -> tuple[sender.PoseAt, float | None]:
    """The pose function to replay and its natural duration (None: endless)."""
    if args.file is None:
        return (lambda t: synthetic.head_pose(t)), None
    track = tracks.load(args.file)
    if args.loop:
        return (lambda t: track.sample(t % track.duration_s)), None
    return track.sample, track.duration_s


def encoder(args: argparse.Namespace) -> sender.Encoder:
    if args.format == "osc":
        return sender.osc_pose_datagram(args.body)
    return sender.dtrack_pose_datagram(args.dtrack_id)


Job = Coroutine[Any, Any, sender.SendStats]


def track_job(args: argparse.Namespace, port: int) -> Job:
    """The head track's send (OSError or tracks.ParseError for a file that cannot be read)."""
    pose_at, natural = pose_source(args)
    duration = args.duration_s if args.duration_s is not None else natural
    logger.info(
        "sending %s head frames to %s:%d at %g Hz", args.format, args.host, port, args.rate_hz
    )
    return sender.send_track(
        args.host, port, pose_at, encoder(args), rate_hz=args.rate_hz, duration_s=duration
    )


def attacker_job(args: argparse.Namespace, port: int, files: ExitStack) -> Job:
    """The attacker's send (ValueError for settings that cannot be, OSError for the truth)."""
    if args.file is not None:
        raise ValueError("--file replays a recording, --synthetic attacker makes its own")
    settings = attacker.Settings(
        seed=args.seed, place_m=args.attacker_at, speed_m_s=args.punch_speed_m_s,
        reach_m=args.reach_m, range_m=args.range_m,
    )  # fmt: skip
    truth = None
    if args.truth:  # opened here so that a bad path is a usage error; the stack closes it
        truth = files.enter_context(Path(args.truth).open("w", encoding="utf-8"))  # noqa: SIM115
    url = f"http://{args.host}:8000" if args.server_http is None else args.server_http or None
    if args.format == "osc":
        encode = sender.osc_bodies_datagram()
    else:
        encode = sender.dtrack_bodies_datagram(args.dtrack_ids)
    logger.info("attacking over %s to %s:%d, aiming from %s", args.format, args.host, port, url)
    return attack_run.run(
        args.host, port, settings, FighterPlace(url, args.fighter_at), encode,
        rate_hz=args.rate_hz, duration_s=args.duration_s, truth=truth,
    )  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    port = args.port or (9000 if args.format == "osc" else 5000)
    with ExitStack() as files:
        try:
            if not 30.0 <= args.rate_hz <= 300.0:
                raise ValueError("--rate-hz must be within 30..300")
            attacking = args.synthetic == "attacker"
            job = attacker_job(args, port, files) if attacking else track_job(args, port)
        except (OSError, ValueError) as exc:  # tracks.ParseError is a ValueError
            print(f"sparring-replay: error: {exc}", file=sys.stderr)
            return 2
        try:
            stats = asyncio.run(job)
        except KeyboardInterrupt:
            return 0
    logger.info("sent %d frames (%d late)", stats.sent, stats.late)
    return 0


if __name__ == "__main__":
    sys.exit(main())
