"""The search's settings and its answer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SearchConfig:
    """Query settings (the app loads them from its config; these are the defaults).

    Attributes:
        w_q, w_c: eq. 6 weights of the posture distance and the target distance.
        min_candidates: leaves in the clustered walk's first batch of groups (each
            batch doubles).
        max_clusters: most (order, cluster) groups walked once an eligible pose is found.
        max_poses: the walk's budget: once this many eligible leaves are evaluated it
            stops even if its bound has not proved the answer optimal (p99 time cap).
        box_margin_m: slack around each strike box, metres at the actor's scale.
    """

    w_q: float = 1.0
    w_c: float = 1.0
    min_candidates: int = 1024
    max_clusters: int = 100_000
    max_poses: int = 4096
    box_margin_m: float = 0.0

    def __post_init__(self) -> None:
        if self.w_q < 0 or self.w_c < 0 or self.w_q + self.w_c == 0:
            raise ValueError(
                f"weights must be non-negative and not both zero: {self.w_q}, {self.w_c}"
            )
        if min(self.min_candidates, self.max_clusters, self.max_poses) < 1:
            raise ValueError("min_candidates, max_clusters and max_poses must be >= 1")
        if self.box_margin_m < 0:
            raise ValueError("box_margin_m must be >= 0")


@dataclass(frozen=True)
class SearchResult:
    """The chosen strike.

    Attributes:
        clip, clip_index: the chosen clip.
        start_frame: the frame to start it from (the pose matched to the posture).
        hit_frame: the frame where its strike point passes nearest the target.
        contact_frame: the clip's annotated moment of impact.
        cost, d_q, d_c: eq. 6 total and its two distances, metres at the actor's scale.
        reachable: False when no strike box holds the target (the closest strike instead).
        candidates: poses considered after the order filter; pruned_by_box: how many of
            them the box rule dropped.
        align_yaw_rad, align_translation_m: the yaw about +Y then floor shift taking the
            clip's capture coordinates into the fighter's root frame, at the actor's scale
            (multiply the shift by size_c / size_a for the character).
        target_actor_m: c_r, the target brought to the actor's size (eq. 1).
        proven: the bound proved this the optimum of eq. 6 (always for the exhaustive
            search; False when the clustered walk's budget ended it first).
    """

    clip: str
    clip_index: int
    start_frame: int
    hit_frame: int
    contact_frame: int
    cost: float
    d_q: float
    d_c: float
    reachable: bool
    candidates: int
    pruned_by_box: int
    align_yaw_rad: float
    align_translation_m: tuple[float, float, float]
    target_actor_m: tuple[float, float, float]
    proven: bool = True

    def to_dict(self, search_ms: float | None = None) -> dict[str, Any]:
        """The CLI's JSON keys; the caller times the search (the core has no clock)."""
        return {
            "clip": self.clip,
            "start_frame": self.start_frame,
            "cost": self.cost,
            "d_q": self.d_q,
            "d_c": self.d_c,
            "reachable": self.reachable,
            "search_ms": search_ms,
            "candidates": self.candidates,
            "pruned_by_box": self.pruned_by_box,
            "hit_frame": self.hit_frame,
            "contact_frame": self.contact_frame,
            "align_yaw_rad": self.align_yaw_rad,
            "align_translation_m": list(self.align_translation_m),
            "proven": self.proven,
        }
