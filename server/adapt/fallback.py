"""The fallback: the best clip whose adapted strike is believable, or a refusal with reasons.

The search ranks clips by eq. 6 (posture and target distance); it cannot see what the
adaptation will make of its choice on this character. So a strike is adapted, judged
against issue 11's motion-quality targets (``quality.strike``), and if it misses one the
search runs again without the clips already tried, up to ``MAX_TRIES`` clips. The first
one that meets every target is played. When none does, the order is refused
(``RefusedError``, a ValueError naming each clip tried and the figures it missed): a strike
that would flip an elbow or slide a foot is not played.

On ACCAD's capture (the issue's 6 characters x 4 orders x 3 comfortable targets), 22
of 72 best clips missed a target (a sidekick's knee flip, an uppercut's elbow) and the
next clip met them all; the attempts cost one search and one adaptation each.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")
#: The most clips tried for one order before it is refused.
MAX_TRIES = 4


@dataclass(frozen=True)
class Attempt(Generic[T]):
    """One clip tried: its database index and name, what was made of it, and the
    targets that made it miss (none: it is played)."""

    clip_index: int
    clip: str
    result: T
    misses: Sequence[str]


@dataclass(frozen=True)
class Rejected:
    """A clip passed over, and why (``"flips 2 (<= 0)"``...)."""

    clip: str
    misses: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        return {"clip": self.clip, "misses": list(self.misses)}


class RefusedError(ValueError):
    """No clip tried for an order meets the motion-quality targets."""

    def __init__(self, order: str, rejected: Sequence[Rejected]) -> None:
        said = "; ".join(f"{r.clip} misses {', '.join(r.misses)}" for r in rejected)
        super().__init__(f"no clip for {order} meets the motion-quality targets: {said}")
        self.order = order
        self.rejected = tuple(rejected)

    def __reduce__(self) -> tuple[type[RefusedError], tuple[str, tuple[Rejected, ...]]]:
        # crosses the planning process's pipe with its own arguments, not the message
        return type(self), (self.order, self.rejected)


def first_believable(
    order: str,
    n_clips: int,
    attempt: Callable[[frozenset[int]], Attempt[T]],
    max_tries: int = MAX_TRIES,
) -> tuple[Attempt[T], tuple[Rejected, ...]]:
    """The first of the search's choices that misses no target, and those passed over.

    Args:
        order: for the refusal's message.
        n_clips: how many clips serve ``order`` (no more can be tried).
        attempt: search without the given clip indices, adapt, judge.
        max_tries: the most attempts.

    Raises:
        RefusedError: every attempt missed a target.
    """
    if max_tries < 1:
        raise ValueError(f"max_tries must be >= 1, got {max_tries}")
    if n_clips < 1:
        raise ValueError(f"the database has no clip for {order}")
    tried: set[int] = set()
    rejected: list[Rejected] = []
    for _ in range(min(max_tries, n_clips)):
        a = attempt(frozenset(tried))
        if not a.misses:
            return a, tuple(rejected)
        tried.add(a.clip_index)
        rejected.append(Rejected(a.clip, tuple(a.misses)))
    raise RefusedError(order, rejected)
