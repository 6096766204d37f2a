"""`sparring serve`: the real-time server."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import json
import logging
import sys
from typing import TYPE_CHECKING

from sparring.server import config, record, startup, stopping
from sparring.server.behaviour.clips import builtin_library
from sparring.server.behaviour.strike import make_planner
from sparring.server.cli import Command
from sparring.server.motion import characters

if TYPE_CHECKING:
    from sparring.server import app

logger = logging.getLogger(__name__)


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", help="a TOML configuration file")
    p.add_argument("--host", help="address to bind (default 127.0.0.1)")
    p.add_argument("--http-port", type=int, help="HTTP and WebSocket port (default 8000)")
    p.add_argument("--osc-port", type=int, help="OSC UDP port (default 9000; 0 turns OSC off)")
    p.add_argument("--dtrack-port", type=int, help="DTrack UDP port (default 5000; 0 turns it off)")
    p.add_argument(
        "--vrpn", action="append", metavar="DEVICE@tcp://HOST:PORT", help="a VRPN tracker"
    )
    p.add_argument("--rate-hz", type=float, help="simulation and stream rate (default 60)")
    p.add_argument(
        "--gc", choices=config.GC_MODES, help="garbage collection (default idle; server/collector)"
    )
    p.add_argument("--token", help="supervisor token (default: $SPARRING_TOKEN or generated)")
    p.add_argument(
        "--tracker-token",
        help="the headset tracker's token (/ws/tracker; default: $SPARRING_TRACKER_TOKEN or "
        "generated)",
    )
    p.add_argument(
        "--replay",
        dest="replay",
        action="store_true",
        default=None,
        help="run the built-in simulated user (default: only with no tracker configured)",
    )
    p.add_argument("--no-replay", dest="replay", action="store_false")
    p.add_argument(
        "--autonomous",
        action="store_true",
        default=None,
        help="the fighter also picks when and how to strike (the supervisor can pause it)",
    )
    p.add_argument(
        "--difficulty",
        type=int,
        choices=range(1, 6),
        help="1-5: the fighter's reaction time, share defended and aggression (default 3)",
    )
    p.add_argument("--record-dir", help="where session logs go ('' turns recording off)")
    p.add_argument("--db", dest="database", help="a search database file (default: built-in)")
    p.add_argument(
        "--motions",
        dest="motions_dir",
        help="the BVH folder the --db was built from, checked against the clips it holds "
        "(default: use them as held)",
    )


def load_config(args: argparse.Namespace) -> config.Config:
    overrides = {
        "host": args.host,
        "http_port": args.http_port,
        "osc_port": args.osc_port,
        "dtrack_port": args.dtrack_port,
        "rate_hz": args.rate_hz,
        "gc": args.gc,
        "token": args.token,
        "tracker_token": args.tracker_token,
        "replay": args.replay,
        "vrpn": tuple(args.vrpn) if args.vrpn else None,
        "record_dir": args.record_dir,
        "database": args.database,
        "motions_dir": args.motions_dir,
    }
    cfg = config.load(args.config, overrides)
    spar = {"autonomous": args.autonomous, "difficulty": args.difficulty}
    spar = {k: v for k, v in spar.items() if v is not None}
    if spar:
        cfg = dataclasses.replace(cfg, spar=dataclasses.replace(cfg.spar, **spar))
    # Before anything slow loads, so a typo fails in a fraction of a second.
    startup.check_vrpn(cfg.vrpn, "--vrpn" if args.vrpn else "vrpn")
    return cfg


def _announce(cfg: config.Config, running: app.Running) -> None:
    base = f"http://{cfg.host}:{running.http_port}"
    print(f"Sparring is running at {running.server.cfg.rate_hz:g} Hz", flush=True)
    print(f"  viewer:     {base}/", flush=True)
    print(f"  supervisor: {base}/supervisor?token={running.server.token}", flush=True)
    print(f"  headset:    {base}/?tracker_token={running.server.tracker_token}", flush=True)
    if running.server.osc_port:
        print(f"  OSC in:     udp {cfg.host}:{running.server.osc_port}", flush=True)
    if running.server.dtrack_port:
        print(f"  DTrack in:  udp {cfg.host}:{running.server.dtrack_port}", flush=True)
    if running.server.log is not None:
        print(f"  recording:  {running.server.log.path}", flush=True)
    if cfg.replay_enabled:
        print("  simulated user: on (--no-replay to turn it off)", flush=True)


def _run(args: argparse.Namespace) -> int:
    """Check, bind, load, serve; Ctrl-C or SIGTERM at any point ends it with exit 0."""
    stopping.interrupt_on_sigterm()
    with contextlib.suppress(KeyboardInterrupt):
        _serve(load_config(args))
    return 0


def _serve(cfg: config.Config) -> None:
    from sparring.server import app  # the web stack loads once the arguments are known good

    if cfg.host not in ("127.0.0.1", "localhost", "::1") and cfg.token is None:
        logger.warning(
            "binding %s with a generated token: share the supervisor URL with care", cfg.host
        )
    checked = startup.check_planning(cfg)  # the database and its clips, before any port
    with contextlib.closing(startup.bind(cfg)) as bound:
        chars = characters.library()
        library = builtin_library()
        # A planning process builds its own planner from cfg; a thread shares this one.
        planner = (checked or make_planner(cfg)) if cfg.planning == "thread" else None
        asyncio.run(app.run(cfg, library, chars, planner, lambda r: _announce(cfg, r), bound))


def _configure_latency(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--seconds", type=float, default=30.0, help="measuring time (default 30)")
    p.add_argument("--clients", type=int, default=10, help="viewers connected (default 10)")


def _run_latency(args: argparse.Namespace) -> int:
    from sparring.bench import latency

    return latency.main(args.json, args.seconds, args.clients)


def _configure_replay(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", help="a session log (JSON lines) written by sparring serve")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--bvh", metavar="OUT_DIR", help="write what each fighter played as BVH files")


def _run_replay(args: argparse.Namespace) -> int:
    from sparring.server.export import Recorder
    from sparring.server.replay_session import replay

    library = builtin_library()
    header = next(iter(record.read(args.log)))
    cfg = config.load(None, {**header["config"], "record_dir": ""}, environ={})
    planner = make_planner(cfg)
    recorder = Recorder() if args.bvh else None
    on_tick = recorder.add if recorder is not None else None
    outcome = replay(args.log, library, characters.library(), planner, on_tick)
    if recorder is not None:
        for path in recorder.write(args.bvh, cfg.rate_hz):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print(json.dumps(outcome.to_dict(), indent=2))
    else:
        for a, b in zip(outcome.logged, outcome.replayed, strict=False):
            print(f"{a.t_s:9.3f} s {a.order}: {a.clip} error {a.error_m}", end="")
            print(f" -> replayed {b.clip} error {b.error_m}")
        print("same strikes" if outcome.same else "DIFFERENT strikes")
    return 0 if outcome.same else 1


def _configure_soak(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--seconds", type=float, default=60.0, help="loaded time (default 60)")
    p.add_argument("--viewers", type=int, default=20, help="stream viewers (default 20)")
    p.add_argument("--slow", type=int, default=3, help="of which slow readers (default 3)")
    p.add_argument("--flood-pps", type=float, default=5000.0, help="OSC datagrams/s (5000)")
    p.add_argument("--order-period-s", type=float, default=0.2, help="0: no orders (0.2)")
    p.add_argument("--gc", choices=config.GC_MODES, default="idle", help="the server's --gc")


def _run_soak(args: argparse.Namespace) -> int:
    from sparring.bench import soak

    load = soak.Load(
        seconds=args.seconds,
        viewers=args.viewers,
        slow=args.slow,
        flood_pps=args.flood_pps,
        order_period_s=args.order_period_s,
        gc=args.gc,
    )
    return soak.main(args.json, load)


def _configure_spar(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--seconds", type=float, default=30.0, help="attacked time per level (30)")
    p.add_argument("--speed-m-s", type=float, default=6.0, help="punch peak speed (6)")
    p.add_argument("--levels", default="5,1", help="difficulty levels, comma-separated (5,1)")


def _run_spar(args: argparse.Namespace) -> int:
    from sparring.bench import spar

    levels = tuple(int(x) for x in args.levels.split(",") if x)
    settings = spar.Settings(seconds=args.seconds, speed_m_s=args.speed_m_s, levels=levels)
    return spar.main(args.json, settings)


def _configure_viewer(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--windows", type=int, default=5, help="timed windows per body (5)")
    p.add_argument("--window-s", type=float, default=4.0, help="seconds per window (4)")


def _run_viewer(args: argparse.Namespace) -> int:
    from sparring.bench import viewer

    return viewer.main(args.json, viewer.Settings(windows=args.windows, window_s=args.window_s))


COMMANDS = [
    Command(("serve",), "run the real-time server", _configure, _run),
    Command(
        ("replay-session",),
        "re-run a recorded session, check its strikes",
        _configure_replay,
        _run_replay,
    ),
    Command(
        ("bench", "latency"),
        "measure the live server's latencies",
        _configure_latency,
        _run_latency,
    ),
    Command(
        ("bench", "spar"),
        "the synthetic attacker against a live server: detection, defences, hits",
        _configure_spar,
        _run_spar,
    ),
    Command(
        ("bench", "viewer"),
        "the viewer's frame rate in headless Chromium: capsules, skin, skin with shadows",
        _configure_viewer,
        _run_viewer,
    ),
    Command(
        ("bench", "soak"),
        "a loaded server on loopback: tick, memory, slow viewers, OSC flood, orders",
        _configure_soak,
        _run_soak,
    ),
]
