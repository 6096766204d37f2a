"""The server's one typed configuration: defaults < TOML file < environment < flags.

Every unit is in a name (``rate_hz``, ``lost_after_s``). Network defaults bind to
127.0.0.1. Environment variables are ``SPARRING_<FIELD>`` for the top-level fields
(``SPARRING_HTTP_PORT=8080``, ``SPARRING_TOKEN=...``). A TOML file mirrors the
dataclasses: top-level keys, plus ``[tracking]``, ``[search]``, ``[spar]``, ``[[fighters]]`` and
``[[walls]]`` tables. Unknown keys are errors, so a typo does not pass silently.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

GC_MODES = ("idle", "freeze", "python")  # see server/collector.py
# The user's bodies a tracker can report, by role; "head" is also the strike target.
TRACKED_BODIES = ("head", "hand_left", "hand_right", "foot_left", "foot_right")


def _default_ids() -> dict[str, int]:
    return {"head": 0, "hand_left": 1, "hand_right": 2}


class ConfigError(ValueError):
    """A configuration value that cannot be used: names the key and the source."""


@dataclass(frozen=True)
class TrackingConfig:
    head_body: str = "head"  # OSC body name (/tracker/<body>/pose) of the user's head
    # Tracker ids of the user's bodies by role (TRACKED_BODIES): DTrack 6d body ids (from 0
    # on the wire) and VRPN sensor numbers; OSC names them in its address instead.
    dtrack_bodies: dict[str, int] = field(default_factory=_default_ids)
    vrpn_sensors: dict[str, int] = field(default_factory=_default_ids)
    calibration: str = "identity"  # OSC and VRPN poses: "identity" or "dtrack-room" (Z up, mm)
    dtrack_calibration: str = "dtrack-room"  # DTrack's own UDP output (Z up, mm by default)
    osc_quat_order: str = "xyzw"  # "wxyz" for bridges that send w first
    lost_after_s: float = 0.5  # no head frame for this long: tracking lost
    guard_after_s: float = 2.0  # lost for this long: back to guard
    max_speed_m_s: float = 6.0  # faster head jumps are tracker glitches (teleports)
    max_limb_speed_m_s: float = 25.0  # the same for hands and feet (a punch peaks near 10)
    target_from: str = "head"  # the strike target: "head" (body position) or "markers"
    # ("markers": the centroid of the DTrack 3d markers on the head, as in the paper)

    def __post_init__(self) -> None:
        if self.target_from not in ("head", "markers"):
            raise ConfigError(
                f"tracking.target_from must be 'head' or 'markers', got {self.target_from!r}"
            )
        for key in ("dtrack_bodies", "vrpn_sensors"):
            _check_ids(f"tracking.{key}", getattr(self, key))

    def names(self, ids: dict[str, int]) -> dict[int, str]:
        """Tracker id -> the body name samples carry (the head's is ``head_body``)."""
        return {i: self.head_body if role == "head" else role for role, i in ids.items()}


def _check_ids(key: str, ids: dict[str, int]) -> None:
    unknown = sorted(set(ids) - set(TRACKED_BODIES))
    if unknown:
        raise ConfigError(f"{key}: unknown bod(ies) {unknown}; known: {list(TRACKED_BODIES)}")
    if any(i < 0 for i in ids.values()) or len(set(ids.values())) != len(ids):
        raise ConfigError(f"{key}: ids must be distinct and >= 0, got {ids}")


@dataclass(frozen=True)
class SearchConfig:
    w_posture: float = 1.0  # w_q of the paper's eq. 6
    w_constraint: float = 1.0  # w_c of the paper's eq. 6


@dataclass(frozen=True)
class SparConfig:
    """The user strikes back (server/behaviour/defending.py)."""

    defend: bool = True  # the fighter blocks, slips and ducks the user's strikes
    difficulty: int = 3  # 1-5: reaction time and share of strikes defended
    seed: int = 0  # the draws of which strikes are defended (a session replays the same)
    autonomous: bool = False  # the fighter also picks when and how to strike on its own
    # With a database: defend with its own captured defences (adapted per character) rather
    # than the built-in ones. Off by default: they defend fewer punches yet (0.5-1.0 of the
    # test's, the built-in 0.92-1.0; tests/behaviour/test_world_captured_defence.py).
    captured_defences: bool = False

    def __post_init__(self) -> None:
        if not 1 <= self.difficulty <= 5:
            raise ConfigError(f"spar.difficulty must be 1..5, got {self.difficulty}")


@dataclass(frozen=True)
class FighterConfig:
    id: int = 0
    character: str = "master"


@dataclass(frozen=True)
class WallConfig:
    """A CAVE wall (or any physical screen): its corners in world metres."""

    name: str = "front"
    lower_left_m: tuple[float, float, float] = (-1.5, 0.0, -1.5)
    lower_right_m: tuple[float, float, float] = (1.5, 0.0, -1.5)
    upper_left_m: tuple[float, float, float] = (-1.5, 2.5, -1.5)


@dataclass(frozen=True)
class Config:
    host: str = "127.0.0.1"
    http_port: int = 8000
    osc_port: int = 9000  # 0: OSC off
    dtrack_port: int = 5000  # 0: DTrack off
    vrpn: tuple[str, ...] = ()  # "Head0@tcp://host:3883"
    rate_hz: float = 60.0
    gc: str = "idle"  # "idle": start-up heap frozen, collections between ticks (server/collector)
    planning: str = "process"  # strike planning in a "process" of its own or a "thread"
    replay: bool | None = None  # simulated user; None: on only when no tracker is configured
    replay_rate_hz: float = 120.0
    token: str | None = None  # supervisor token; None: generated at start
    # The headset tracker's token (/ws/tracker; the supervisor token is accepted there too);
    # None: generated at start. It lets a page send the user's poses, nothing else.
    tracker_token: str | None = None
    tracker_rate_hz: float = 150.0  # /ws/tracker messages a client may send a second
    osc_order_sources: tuple[str, ...] = ("127.0.0.0/8", "::1/128")
    max_body_bytes: int = 16384
    # Connections held at once on the HTTP port (viewers, supervisors, API calls); 0: the
    # most this process's fd limit allows (server/output/connections.py); more is refused.
    max_connections: int = 0
    header_timeout_s: float = 10.0  # a connection sends a complete request head in this time
    keep_alive_s: int = 5  # an idle connection between two requests is closed after this
    # Host header names served besides the defaults (the bound address, localhost,
    # 127.0.0.1, ::1, this machine's name); "*.lab.example" patterns; "*": any host.
    allowed_hosts: tuple[str, ...] = ()
    ws_rate_hz: float = 50.0  # WebSocket messages a client may send a second (bursts of 2x)
    database: str | None = (
        None  # a search database file (sparring db build); None: the built-in library
    )
    motions_dir: str | None = None  # optional: checked to hold the files the database holds
    record_dir: str | None = "~/.local/state/sparring/sessions"  # session logs; "" or None: off
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    spar: SparConfig = field(default_factory=SparConfig)
    fighters: tuple[FighterConfig, ...] = (FighterConfig(),)
    walls: tuple[WallConfig, ...] = (WallConfig(),)

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate_hz <= 1000.0:
            raise ConfigError(f"rate_hz must be in 1..1000, got {self.rate_hz}")
        for name in ("http_port", "osc_port", "dtrack_port"):
            port = getattr(self, name)
            if not 0 <= port <= 65535:
                raise ConfigError(f"{name} must be a port number, got {port}")
        if not 1.0 <= self.tracker_rate_hz <= 1000.0:
            raise ConfigError(f"tracker_rate_hz must be in 1..1000, got {self.tracker_rate_hz}")
        if self.max_connections < 0:
            raise ConfigError(f"max_connections must be >= 0, got {self.max_connections}")
        if not (self.header_timeout_s > 0 and self.keep_alive_s >= 1):
            raise ConfigError(
                "header_timeout_s must be > 0 and keep_alive_s >= 1, got "
                f"{self.header_timeout_s} and {self.keep_alive_s}"
            )
        if self.gc not in GC_MODES:
            raise ConfigError(f"gc must be one of {', '.join(GC_MODES)}, got {self.gc!r}")
        if self.planning not in ("process", "thread"):
            raise ConfigError(f"planning must be 'process' or 'thread', got {self.planning!r}")
        if not self.fighters:
            raise ConfigError("at least one fighter is needed")
        ids = [f.id for f in self.fighters]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"fighter ids must be unique, got {ids}")

    @property
    def trackers_configured(self) -> bool:
        """True when a real tracker source was asked for explicitly (VRPN)."""
        return bool(self.vrpn)

    @property
    def replay_enabled(self) -> bool:
        return (not self.trackers_configured) if self.replay is None else self.replay


def _coerce(value: Any, hint: Any, key: str, source: str) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: {key} must be a table")
        return _build(hint, value, source, prefix=f"{key}.")
    if origin in (types.UnionType, typing.Union):
        if value is None:
            return None
        arg = next(a for a in typing.get_args(hint) if a is not type(None))
        return _coerce(value, arg, key, source)
    if origin is dict:
        return _mapping(value, typing.get_args(hint)[1], key, source)
    if origin is tuple:
        args = typing.get_args(hint)
        if isinstance(value, str):
            value = [v for v in value.split(",") if v]
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{source}: {key} must be a list")
        inner = args[0] if args[-1] is Ellipsis else None
        if inner is None and len(args) != len(value):
            raise ConfigError(f"{source}: {key} needs {len(args)} values")
        return tuple(
            _coerce(v, inner or args[i], f"{key}[{i}]", source) for i, v in enumerate(value)
        )
    return _scalar(value, hint, key, source)


def _mapping(value: Any, inner: Any, key: str, source: str) -> dict[str, Any]:
    """A TOML table, or "a=1,b=2" from the environment or a flag."""
    if isinstance(value, str):
        pairs = [p.partition("=") for p in value.split(",") if p]
        if any(not sep for _, sep, _ in pairs):
            raise ConfigError(f"{source}: {key} must be name=value pairs, got {value!r}")
        value = {k.strip(): v.strip() for k, _, v in pairs}
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {key} must be a table")
    return {str(k): _scalar(v, inner, f"{key}.{k}", source) for k, v in value.items()}


def _scalar(value: Any, hint: Any, key: str, source: str) -> Any:
    try:
        if hint is bool:
            if isinstance(value, str):
                if value.lower() not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                    raise ValueError(value)
                return value.lower() in ("1", "true", "yes", "on")
            if not isinstance(value, bool):
                raise ValueError(value)
            return value
        if hint is int and isinstance(value, float) and not value.is_integer():
            raise ValueError(value)
        return hint(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: {key} must be {hint.__name__}, got {value!r}") from None


def _build(cls: type, values: dict[str, Any], source: str, prefix: str = "") -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {', '.join(prefix + u for u in unknown)}")
    kwargs = {k: _coerce(v, hints[k], prefix + k, source) for k, v in values.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _env_values(environ: typing.Mapping[str, str]) -> dict[str, Any]:
    tables = {"tracking", "search", "spar", "fighters", "walls"}
    top = {f.name for f in dataclasses.fields(Config)} - tables
    return {
        k[len("SPARRING_") :].lower(): v
        for k, v in environ.items()
        if k.startswith("SPARRING_") and k[len("SPARRING_") :].lower() in top
    }


def load(
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    environ: typing.Mapping[str, str] | None = None,
) -> Config:
    """The configuration: defaults, then the TOML file, then ``SPARRING_*``, then ``overrides``."""
    merged: dict[str, Any] = {}
    if path is not None:
        try:
            merged.update(tomllib.loads(Path(path).read_text(encoding="utf-8")))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{path}: {exc}") from None
    merged.update(_env_values(os.environ if environ is None else environ))
    merged.update({k: v for k, v in (overrides or {}).items() if v is not None})
    source = str(path) if path else "configuration"
    if "fighters" in merged:
        merged["fighters"] = [
            _build(FighterConfig, f, source, "fighters.") for f in merged["fighters"]
        ]
    if "walls" in merged:
        merged["walls"] = [_build(WallConfig, w, source, "walls.") for w in merged["walls"]]
    fighters = merged.pop("fighters", None)
    walls = merged.pop("walls", None)
    cfg: Config = _build(Config, merged, source)
    if fighters is not None:
        cfg = dataclasses.replace(cfg, fighters=tuple(fighters))
    if walls is not None:
        cfg = dataclasses.replace(cfg, walls=tuple(walls))
    return cfg
