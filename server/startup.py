"""What ``sparring serve`` checks and binds before it says it is running.

A server that starts and then cannot do its job is worse than one that refuses to
start: an operator sees "running" and a healthy ``/api/health`` while every order
fails. So the start-up path, in this order, before anything slow loads:

1. ``check_vrpn``: each VRPN address (``--vrpn`` or the configuration's) parses;
2. ``check_planning``: the ``--db`` database and every clip it names load in this
   process (about a second for a capture folder), although a planning process later
   builds its own planner from the same files;
3. ``bind``: the HTTP, OSC and DTrack ports are bound here, and the bound sockets are
   handed to uvicorn and the input edges, so nothing can take a port in between.

Each failure is one ``StartupError`` line naming the flag, the value and the problem;
``sparring``'s command line prints it and exits 2.
"""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from sparring.server.behaviour.strike import Planner, make_planner
from sparring.server.config import Config
from sparring.server.input import vrpn_wire
from sparring.server.search.dbfile import DatabaseError

BACKLOG = 2048  # uvicorn's default listen backlog
TCP, UDP, PASSIVE = socket.SOCK_STREAM, socket.SOCK_DGRAM, socket.AI_PASSIVE


class StartupError(ValueError):
    """The server cannot start: names the flag, its value and the problem."""


def check_vrpn(urls: Iterable[str], source: str = "--vrpn") -> None:
    """Every VRPN address parses (else ``StartupError`` naming ``source`` and the address)."""
    for url in urls:
        try:
            vrpn_wire.parse_url(url)
        except ValueError as exc:
            raise StartupError(f"{source}: {exc}") from None


def check_planning(cfg: Config) -> Planner | None:
    """The planner for ``cfg.database`` with every clip ready; None for the built-in library.

    The built-in library ships with the program (its tests load it); a database file
    and its clips (checked against ``--motions`` when given) come from the operator, so
    they are read here, once, in full: the file, each clip parsed, each converted as a
    strike would use it.
    """
    if cfg.database is None:
        return None
    folder = cfg.motions_dir
    if folder is not None and not Path(folder).is_dir():
        raise StartupError(f"--motions {folder}: no such folder")
    try:
        planner = make_planner(cfg)
    except DatabaseError as exc:  # it names the file and, for a clip, the clip
        raise StartupError(f"--db: {exc}") from None
    for info in planner.db.clips:
        try:
            planner.clip(info.name)
        except (OSError, ValueError) as exc:
            raise StartupError(
                f"--db {cfg.database}: clip {info.name!r} cannot be used: {exc}"
            ) from None
    return planner


@dataclass
class Bound:
    """The server's sockets, bound and not yet served (None: that input is off)."""

    http: socket.socket
    osc: socket.socket | None
    dtrack: socket.socket | None

    def close(self) -> None:
        for sock in (self.http, self.osc, self.dtrack):
            if sock is not None:
                sock.close()


def bind(cfg: Config) -> Bound:
    """Bind the HTTP (TCP), OSC and DTrack (UDP) ports of ``cfg``, or ``StartupError``."""
    with contextlib.ExitStack() as opened:  # a later port in use closes the earlier ones
        http = opened.enter_context(_bind(cfg.host, cfg.http_port, TCP, "--http-port"))
        osc = dtrack = None
        if cfg.osc_port:
            osc = opened.enter_context(_bind(cfg.host, cfg.osc_port, UDP, "--osc-port"))
        if cfg.dtrack_port:
            dtrack = opened.enter_context(_bind(cfg.host, cfg.dtrack_port, UDP, "--dtrack-port"))
        opened.pop_all()
    return Bound(http, osc, dtrack)


def _bind(host: str, port: int, kind: socket.SocketKind, flag: str) -> socket.socket:
    where = f"{'tcp' if kind == TCP else 'udp'} {host}:{port}"
    try:
        family, _, _, _, address = socket.getaddrinfo(host, port, type=kind, flags=PASSIVE)[0]
    except socket.gaierror as exc:
        raise StartupError(f"--host {host}: cannot be resolved ({exc.strerror})") from None
    sock = socket.socket(family, kind)
    try:
        if kind == TCP:
            # As asyncio does for servers: a restart need not wait out TIME_WAIT.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        if kind == TCP:
            sock.listen(BACKLOG)
        sock.setblocking(False)
    except OSError as exc:
        sock.close()
        raise StartupError(f"{flag} {port}: cannot bind {where}: {exc.strerror}") from None
    return sock
