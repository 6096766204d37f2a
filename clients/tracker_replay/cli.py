"""`sparring-replay`: send a recorded or synthetic head track to a Sparring server."""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
from collections.abc import Sequence

from sparring.clients.tracker_replay import sender, synthetic, tracks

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
    return p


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


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    if not 30.0 <= args.rate_hz <= 300.0:
        print("sparring-replay: error: --rate-hz must be within 30..300", file=sys.stderr)
        return 2
    try:
        pose_at, natural = pose_source(args)
    except (OSError, tracks.ParseError) as exc:
        print(f"sparring-replay: error: {exc}", file=sys.stderr)
        return 2
    port = args.port or (9000 if args.format == "osc" else 5000)
    duration = args.duration_s if args.duration_s is not None else natural
    logger.info(
        "sending %s head frames to %s:%d at %g Hz", args.format, args.host, port, args.rate_hz
    )
    try:
        stats = asyncio.run(
            sender.send_track(
                args.host, port, pose_at, encoder(args), rate_hz=args.rate_hz, duration_s=duration
            )
        )
    except KeyboardInterrupt:
        return 0
    logger.info("sent %d frames (%d late)", stats.sent, stats.late)
    return 0


if __name__ == "__main__":
    sys.exit(main())
