"""A skeleton: joint names, the hierarchy, and rest offsets in metres.

Joints are stored parents-first (``parents[j] < j``), as a BVH file lists them, so
forward kinematics can sweep the tree one depth level at a time. BVH-only details
(rotation order and position channels of each joint, End Sites) ride along so a
file can be written back as it was read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

#: The six BVH channel names a joint may carry, in any order.
POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Joint hierarchy with rest offsets.

    Attributes:
        names: ``(J,)`` unique joint names.
        parents: ``(J,)`` int, parent index, -1 for the root (only joint 0).
        offsets_m: ``(J, 3)`` rest offset of each joint from its parent, metres, in
            the parent's frame (the root's is its rest position in the world).
        channels: per joint, its BVH channel names in file order (3 or 6 of them).
        end_parents: ``(E,)`` int, the joint each End Site hangs from.
        end_offsets_m: ``(E, 3)`` End Site offsets, metres, in that joint's frame.
    """

    names: tuple[str, ...]
    parents: NDArray[np.int64]
    offsets_m: NDArray[np.float64]
    channels: tuple[tuple[str, ...], ...] = ()
    end_parents: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    end_offsets_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        n = len(self.names)
        object.__setattr__(self, "parents", np.asarray(self.parents, dtype=np.int64))
        object.__setattr__(self, "offsets_m", np.asarray(self.offsets_m, dtype=np.float64))
        object.__setattr__(self, "end_parents", np.asarray(self.end_parents, dtype=np.int64))
        object.__setattr__(
            self, "end_offsets_m", np.asarray(self.end_offsets_m, dtype=np.float64).reshape(-1, 3)
        )
        if not self.channels:
            default = (*POSITION_CHANNELS, "Zrotation", "Xrotation", "Yrotation")
            chans = (default,) + (("Zrotation", "Xrotation", "Yrotation"),) * (n - 1)
            object.__setattr__(self, "channels", chans[:n])
        self._check(n)

    def _check(self, n: int) -> None:
        if n == 0:
            raise ValueError("a skeleton needs at least one joint")
        if len(set(self.names)) != n:
            raise ValueError("joint names must be unique")
        if self.parents.shape != (n,) or self.offsets_m.shape != (n, 3):
            raise ValueError(
                f"parents {self.parents.shape} and offsets_m {self.offsets_m.shape} "
                f"must be ({n},) and ({n}, 3)"
            )
        if self.parents[0] != -1 or np.any(self.parents[1:] < 0):
            raise ValueError("joint 0 must be the only root (parent -1)")
        if np.any(self.parents[1:] >= np.arange(1, n)):
            raise ValueError("joints must be listed parents first (parents[j] < j)")
        if len(self.channels) != n:
            raise ValueError(f"channels lists {len(self.channels)} joints, expected {n}")
        if self.end_parents.shape[0] != self.end_offsets_m.shape[0]:
            raise ValueError("end_parents and end_offsets_m disagree in length")
        if not np.all(np.isfinite(self.offsets_m)):
            raise ValueError("offsets must be finite")

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the joint called ``name`` (KeyError naming it if absent)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no joint named {name!r} in this skeleton") from None

    @cached_property
    def _index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    @cached_property
    def depth(self) -> NDArray[np.int64]:
        """``(J,)`` number of ancestors of each joint."""
        d = np.zeros(self.n_joints, dtype=np.int64)
        for j in range(1, self.n_joints):
            d[j] = d[self.parents[j]] + 1
        return d

    @cached_property
    def levels(self) -> tuple[NDArray[np.int64], ...]:
        """Joint indices grouped by depth, root level first (for level-wise sweeps)."""
        return tuple(np.flatnonzero(self.depth == k) for k in range(int(self.depth.max()) + 1))

    def children(self, j: int) -> NDArray[np.int64]:
        return np.flatnonzero(self.parents == j)

    def subtree(self, j: int) -> NDArray[np.bool_]:
        """``(J,)`` True for joint ``j`` and every joint below it (parents come first)."""
        inside = np.zeros(len(self.names), dtype=bool)
        inside[j] = True
        for k in range(j + 1, len(self.names)):
            inside[k] = inside[self.parents[k]]
        return inside

    def chain(self, ancestor: str, joint: str) -> list[int]:
        """Joint indices from ``ancestor`` down to ``joint`` inclusive."""
        a, j = self.index(ancestor), self.index(joint)
        path = [j]
        while path[-1] != a:
            if path[-1] <= 0:
                raise ValueError(f"{ancestor!r} is not an ancestor of {joint!r}")
            path.append(int(self.parents[path[-1]]))
        return path[::-1]

    def rotation_order(self, j: int) -> str:
        """Intrinsic Euler order of joint ``j``'s rotation channels, e.g. ``"ZXY"``."""
        return "".join(c[0] for c in self.channels[j] if c in ROTATION_CHANNELS)

    def has_position(self, j: int) -> bool:
        return any(c in POSITION_CHANNELS for c in self.channels[j])

    @property
    def n_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    def with_offsets(self, offsets_m: NDArray[np.float64]) -> Skeleton:
        """The same hierarchy with other rest offsets (end sites unchanged)."""
        return Skeleton(
            self.names, self.parents, offsets_m, self.channels, self.end_parents, self.end_offsets_m
        )

    def scaled(self, factor: float) -> Skeleton:
        """The skeleton with every length multiplied by ``factor``."""
        return Skeleton(
            self.names,
            self.parents,
            self.offsets_m * factor,
            self.channels,
            self.end_parents,
            self.end_offsets_m * factor,
        )
