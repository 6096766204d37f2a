"""Characters: named segment lengths on the humanoid topology, loaded from JSON files.

A character file holds ``name``, ``height_m`` (top of the head, checked against the
segments to within ``HEIGHT_TOLERANCE_M``), ``segments_m`` (every segment of
``sparring.server.motion.humanoid.SEGMENTS`` plus ``head``) and ``strike_joints``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from sparring.server.motion import humanoid
from sparring.server.motion.skeleton import Skeleton

HEIGHT_TOLERANCE_M = 0.005
DEFAULT_CHARACTER = "master"


class CharacterError(ValueError):
    """A character file that cannot be used: names the file and what is wrong."""


@dataclass(frozen=True, eq=False)
class Character:
    """A fighter's body: the humanoid skeleton with this character's segment lengths."""

    name: str
    height_m: float
    segments_m: dict[str, float]
    strike_joints: dict[str, str]
    description: str = ""
    skeleton: Skeleton = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "skeleton", humanoid.build_skeleton(self.segments_m))
        computed = humanoid.standing_height_m(self.segments_m)
        if abs(computed - self.height_m) > HEIGHT_TOLERANCE_M:
            raise ValueError(f"height_m is {self.height_m} but the segments give {computed:.3f} m")
        for role, joint in self.strike_joints.items():
            if joint not in self.skeleton.names:
                raise ValueError(f"strike joint {role}={joint!r} is not a joint")

    def strike_joint(self, order: str) -> str:
        """The joint whose origin strikes for an order such as ``"kick-left"``."""
        kind, side = order.split("-")
        return self.strike_joints[("foot_" if kind == "kick" else "fist_") + side]

    def summary(self) -> dict[str, Any]:
        return {"name": self.name, "height_m": self.height_m, "segments_m": dict(self.segments_m)}


def from_dict(doc: dict[str, Any]) -> Character:
    return Character(
        name=str(doc["name"]),
        height_m=float(doc["height_m"]),
        segments_m={str(k): float(v) for k, v in doc["segments_m"].items()},
        strike_joints=dict(doc.get("strike_joints", humanoid.STRIKE_JOINTS)),
        description=str(doc.get("description", "")),
    )


def load(path: str | Path) -> Character:
    """Read one character file (``CharacterError`` naming it if it is unusable)."""
    path = Path(path)
    try:
        return from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise CharacterError(f"{path}: {type(exc).__name__}: {exc}") from None


def builtin_dir() -> Path:
    return Path(str(resources.files("sparring.server.data") / "characters"))


def library(folder: str | Path | None = None) -> dict[str, Character]:
    """Every character in ``folder`` (default: the built-in ones), by name, sorted."""
    folder = Path(folder) if folder is not None else builtin_dir()
    if not folder.is_dir():
        raise CharacterError(f"{folder}: no such folder of characters")
    chars = [load(p) for p in sorted(folder.glob("*.json"))]
    if not chars:
        raise CharacterError(f"{folder}: no character files (*.json)")
    names = [c.name for c in chars]
    if len(set(names)) != len(names):
        raise CharacterError(f"{folder}: two characters share a name: {sorted(names)}")
    return {c.name: c for c in sorted(chars, key=lambda c: c.height_m)}
