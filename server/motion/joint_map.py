"""Joint-name maps: canonical body roles to the joint names of each skeleton convention.

Mocap files name the same joints differently (``LeftUpLeg``, ``UpperLeg_L``, ``lThigh``,
``CC_Base_L_Thigh``...). The maps are data, one JSON file per convention in
``server/data/joint_maps/`` (``{"convention", "description", "notes", "roles"}``, roles
to joint names), so a new rig needs a file, not code. ``detect`` picks the convention
whose joints all exist in a skeleton and binds the roles to joint indices, so search
and adaptation index whole ``(F, J, 3)`` arrays with one integer array.

"left" is the fighter's own left, as the rigs name it. Roles, lowest to highest:
``hips spine chest neck head`` and, per side, ``clavicle shoulder elbow wrist fist
hip knee ankle toe toe_tip`` (``fist`` is the knuckle joint if the rig has one, else the
hand; ``toe_tip`` is a toe-tip joint if any, else the toe base).

The derived measures (leg and arm length, standing height) work on any rest pose,
T-pose or not: they use distances between joints, never rest directions.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sparring.server.motion import humanoid, kinematics
from sparring.server.motion.skeleton import Skeleton

CENTRAL_ROLES = ("hips", "spine", "chest", "neck", "head")
LIMB_ROLES = (
    "clavicle",
    "shoulder",
    "elbow",
    "wrist",
    "fist",
    "hip",
    "knee",
    "ankle",
    "toe",
    "toe_tip",
)
SIDES = ("left", "right")
ROLES: tuple[str, ...] = CENTRAL_ROLES + tuple(f"{r}_{s}" for s in SIDES for r in LIMB_ROLES)

#: Joints of each limb chain: root, middle, end, strike point.
LIMBS: dict[str, tuple[str, str, str, str]] = {
    "arm": ("shoulder", "elbow", "wrist", "fist"),
    "leg": ("hip", "knee", "ankle", "toe_tip"),
}

#: Head joint height as a fraction of standing height: rigs put the head joint at the
#: skull base, about 0.9 H (ACCAD's head End Site is 16 cm above it, humanoid.py's 18 cm).
HEAD_JOINT_FRACTION = 0.9


class JointMapError(ValueError):
    """A joint-map file that cannot be used, or a skeleton no map fits."""


ParseError = JointMapError


@dataclass(frozen=True)
class RoleMap:
    """One convention's roles to joint names, as read from its JSON file."""

    convention: str
    roles: Mapping[str, str]
    description: str = ""
    notes: str = ""

    def __post_init__(self) -> None:
        missing = [r for r in ROLES if r not in self.roles]
        unknown = [r for r in self.roles if r not in ROLES]
        if missing or unknown:
            raise JointMapError(f"{self.convention}: roles missing {missing}, unknown {unknown}")
        bad = [r for r, n in self.roles.items() if not (isinstance(n, str) and n)]
        if bad:
            raise JointMapError(f"{self.convention}: roles {bad} need a joint name")

    def missing_in(self, names: Sequence[str]) -> list[str]:
        """Joint names of this map that the skeleton lacks, sorted."""
        have = set(names)
        return sorted({n for n in self.roles.values() if n not in have})


@dataclass(frozen=True, eq=False)
class JointMap:
    """Roles bound to one skeleton.

    Attributes:
        convention: the map's convention name (``"accad"``...).
        names: role -> joint name.
        index: ``(len(ROLES),)`` int, the joint index of each role in ``ROLES`` order.
    """

    convention: str
    names: Mapping[str, str]
    index: NDArray[np.int64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", np.asarray(self.index, dtype=np.int64))
        if self.index.shape != (len(ROLES),):
            raise ValueError(f"index has shape {self.index.shape}, expected ({len(ROLES)},)")

    def __getitem__(self, role: str) -> int:
        """Joint index of ``role`` (KeyError naming it if it is not a role)."""
        try:
            return int(self.index[ROLES.index(role)])
        except ValueError:
            raise KeyError(f"{role!r} is not a role (roles: {', '.join(ROLES)})") from None

    def indices(self, roles: Sequence[str]) -> NDArray[np.int64]:
        """``(len(roles),)`` joint indices, for fancy indexing ``positions[..., idx, :]``."""
        return np.array([self[r] for r in roles], dtype=np.int64)

    def sided(self, role: str) -> NDArray[np.int64]:
        """``(2,)`` joint indices of a limb role (``"fist"``) on the left then the right."""
        return self.indices([f"{role}_{s}" for s in SIDES])

    def limb(self, limb: str, side: str) -> NDArray[np.int64]:
        """``(4,)`` indices of ``"arm"`` or ``"leg"`` on ``side``: root, middle, end, strike."""
        return self.indices([f"{r}_{side}" for r in LIMBS[limb]])

    def strike_joint(self, kind: str, side: str) -> str:
        """Joint name of the strike point of a ``"kick"`` or ``"punch"`` with ``side``."""
        return self.names[("toe_tip_" if kind == "kick" else "fist_") + side]


def load_map(path: str | Path) -> RoleMap:
    """Read one joint-map file (``JointMapError`` naming it if unusable)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return RoleMap(
            str(doc["convention"]),
            dict(doc["roles"]),
            str(doc.get("description", "")),
            str(doc.get("notes", "")),
        )
    except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError) as exc:
        raise JointMapError(f"{path}: {type(exc).__name__}: {exc}") from None
    except JointMapError as exc:
        raise JointMapError(f"{path}: {exc}") from None


def builtin_dir() -> Path:
    return Path(str(resources.files("sparring.server.data") / "joint_maps"))


def load_maps(folder: str | Path | None = None) -> dict[str, RoleMap]:
    """Every map in ``folder`` (default: the built-in ones), by convention name."""
    folder = Path(folder) if folder is not None else builtin_dir()
    maps = [load_map(p) for p in sorted(folder.glob("*.json"))]
    by_name = {m.convention: m for m in maps}
    if len(by_name) != len(maps):
        raise JointMapError(f"{folder}: two maps share a convention name")
    return by_name


def bind(role_map: RoleMap, skeleton: Skeleton) -> JointMap:
    """``role_map`` bound to ``skeleton`` (JointMapError naming any missing joints)."""
    missing = role_map.missing_in(skeleton.names)
    if missing:
        raise JointMapError(f"{role_map.convention}: skeleton lacks joints {missing}")
    idx = [skeleton.index(role_map.roles[r]) for r in ROLES]
    return JointMap(role_map.convention, dict(role_map.roles), np.array(idx))


def detect(skeleton: Skeleton, maps: Mapping[str, RoleMap] | None = None) -> JointMap:
    """The map whose joint names all exist in ``skeleton``, bound to it.

    When several fit, the one naming the most distinct joints wins (the most specific).
    Raises JointMapError listing, for the closest conventions, the joints they miss.
    """
    maps = load_maps() if maps is None else maps
    if not maps:
        raise JointMapError("no joint maps to detect with")
    fits = [m for m in maps.values() if not m.missing_in(skeleton.names)]
    if fits:
        return bind(max(fits, key=lambda m: len(set(m.roles.values()))), skeleton)
    near = sorted(maps.values(), key=lambda m: len(m.missing_in(skeleton.names)))[:3]
    detail = "; ".join(f"{m.convention} lacks {m.missing_in(skeleton.names)}" for m in near)
    raise JointMapError(
        f"no joint map fits this skeleton (root {skeleton.names[0]!r}, "
        f"{skeleton.n_joints} joints): {detail}"
    )


def _pose(skeleton: Skeleton, positions: NDArray[np.float64] | None) -> NDArray[np.float64]:
    if positions is None:
        return kinematics.rest_positions(skeleton)
    p = np.asarray(positions, dtype=np.float64)
    if p.shape[-2:] != (skeleton.n_joints, 3):
        raise ValueError(f"positions have shape {p.shape}, expected (..., {skeleton.n_joints}, 3)")
    return p


def chain_length_m(
    skeleton: Skeleton,
    jm: JointMap,
    roles: Sequence[str],
    positions: NDArray[np.float64] | None = None,
) -> float:
    """Summed straight distances between consecutive ``roles`` joints, metres.

    Measured on ``positions`` (``(..., J, 3)``: one frame or a whole motion, median over
    frames) or, by default, on the rest pose; for rigid bones both give the bone lengths.
    """
    p = _pose(skeleton, positions)[..., jm.indices(roles), :]
    seg = np.linalg.norm(np.diff(p, axis=-2), axis=-1).sum(axis=-1)
    return float(np.median(seg))


def leg_length_m(
    skeleton: Skeleton, jm: JointMap, positions: NDArray[np.float64] | None = None
) -> float:
    """Mean of the two legs' hip -> knee -> ankle lengths, metres."""
    return float(
        np.mean(
            [
                chain_length_m(skeleton, jm, [f"hip_{s}", f"knee_{s}", f"ankle_{s}"], positions)
                for s in SIDES
            ]
        )
    )


def arm_length_m(
    skeleton: Skeleton, jm: JointMap, positions: NDArray[np.float64] | None = None
) -> float:
    """Mean of the two arms' shoulder -> elbow -> wrist lengths, metres."""
    return float(
        np.mean(
            [
                chain_length_m(
                    skeleton, jm, [f"shoulder_{s}", f"elbow_{s}", f"wrist_{s}"], positions
                )
                for s in SIDES
            ]
        )
    )


#: Hip-joint-to-ankle length as a fraction of standing height (anthropometric tables put
#: the thigh and the shank at about 0.245 H each).
LEG_FRACTION = 0.49


def height_from_leg_m(skeleton: Skeleton, jm: JointMap) -> float:
    """Standing height from the leg bones alone, metres (pose-free, so any rest pose)."""
    return leg_length_m(skeleton, jm) / LEG_FRACTION


def height_from_pose_m(
    skeleton: Skeleton, jm: JointMap, positions: NDArray[np.float64], floor_m: float
) -> float:
    """Standing height from poses, metres: ankle height + straight leg + trunk, over the head.

    ``positions``: ``(..., J, 3)`` metres, Y up, floor at ``floor_m``. The trunk (hip joints
    up to the head joint) is taken at its tallest frame (95th percentile) and the legs are
    straightened, so a crouched fighting stance still gives the standing height.
    """
    p = _pose(skeleton, positions).reshape(-1, skeleton.n_joints, 3)
    # floor_m is the lowest foot joint, which stands a toe joint's height above the sole.
    ankle_y = p[:, jm.sided("ankle"), 1].min(axis=-1) - floor_m + humanoid.TOE_BASE_HEIGHT_M
    trunk = p[:, jm["head"], 1] - p[:, jm.sided("hip"), 1].mean(axis=-1)
    head_joint = np.median(ankle_y) + leg_length_m(skeleton, jm) + np.percentile(trunk, 95)
    return float(head_joint / HEAD_JOINT_FRACTION)


def standing_height_m(
    skeleton: Skeleton,
    jm: JointMap,
    positions: NDArray[np.float64] | None = None,
    floor_m: float | None = None,
) -> float:
    """Actor height estimate (paper eq. 1's size_a), metres.

    The mean of the leg-bone estimate and, given poses and their floor, the pose estimate
    (two independent guesses halve the error of either: Bandai's head joint sits low,
    CC legs are long).
    """
    from_leg = height_from_leg_m(skeleton, jm)
    if positions is None:
        return from_leg
    if floor_m is None:
        raise ValueError("floor_m is needed with positions (see units.floor_m)")
    return 0.5 * (from_leg + height_from_pose_m(skeleton, jm, positions, floor_m))
