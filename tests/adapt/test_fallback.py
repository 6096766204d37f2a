"""The fallback (``adapt.fallback``): the first believable choice, or a refusal naming each."""

from __future__ import annotations

import pytest

from sparring.server.adapt import fallback

#: A fake search's ranking: clip index -> (name, what its strike misses).
RANKED = [(4, "hook", ["flips 2 (<= 0)"]), (1, "cross", ["worst_skating_m 0.03 (<= 0.02)"]),
          (7, "jab", []), (2, "uppercut", [])]  # fmt: skip


def _search(ranked: list[tuple[int, str, list[str]]], seen: list[frozenset[int]]):
    def attempt(exclude: frozenset[int]) -> fallback.Attempt[str]:
        seen.append(exclude)
        index, name, misses = next(r for r in ranked if r[0] not in exclude)
        return fallback.Attempt(index, name, f"motion of {name}", misses)

    return attempt


def test_the_first_clip_that_misses_nothing_is_played_and_the_others_said() -> None:
    seen: list[frozenset[int]] = []
    chosen, rejected = fallback.first_believable("punch-left", 4, _search(RANKED, seen))
    assert chosen.result == "motion of jab"
    assert [r.clip for r in rejected] == ["hook", "cross"]
    assert rejected[0].misses == ("flips 2 (<= 0)",)
    assert seen == [frozenset(), frozenset({4}), frozenset({4, 1})]  # each search skips the tried


def test_a_believable_first_choice_costs_one_attempt() -> None:
    seen: list[frozenset[int]] = []
    chosen, rejected = fallback.first_believable("kick-left", 4, _search(RANKED[2:], seen))
    assert chosen.clip == "jab" and rejected == () and len(seen) == 1


@pytest.mark.parametrize(("n_clips", "max_tries", "tried"), [(2, 4, 2), (9, 1, 1)])
def test_no_believable_clip_within_the_clips_or_the_tries_is_refused(
    n_clips: int, max_tries: int, tried: int
) -> None:
    seen: list[frozenset[int]] = []
    with pytest.raises(fallback.RefusedError) as e:
        fallback.first_believable("punch-right", n_clips, _search(RANKED, seen), max_tries)
    assert len(seen) == tried and len(e.value.rejected) == tried
    assert str(e.value).startswith("no clip for punch-right meets the motion-quality targets: ")
    assert "hook misses flips 2 (<= 0)" in str(e.value)
    assert isinstance(e.value, ValueError)  # the world refuses a failed plan's order


def test_bad_arguments_are_one_clear_error() -> None:
    with pytest.raises(ValueError, match="max_tries must be >= 1"):
        fallback.first_believable("kick-left", 3, _search(RANKED, []), 0)
    with pytest.raises(ValueError, match="no clip for kick-left"):
        fallback.first_believable("kick-left", 0, _search(RANKED, []))
