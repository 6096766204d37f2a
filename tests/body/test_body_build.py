"""Each character's body: one closed surface on its rest skeleton, dressed, thick as the
character is broad, and bound so it follows the bones (skinned here with numpy)."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.server.body import build, style, weights
from sparring.server.motion import characters, kinematics, quat
from sparring.server.motion.characters import Character
from tests.body.test_body_mesher import euler, signed_volume

CHARACTERS = characters.library()


@pytest.fixture(scope="module")
def bodies() -> dict[str, build.Body]:
    return {name: build.build(c) for name, c in CHARACTERS.items()}


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_one_closed_surface_standing_on_the_floor(bodies: dict[str, build.Body], name: str) -> None:
    body = bodies[name]
    chi, shared = euler(body.positions_m, body.triangles)
    assert chi == 2 and np.all(shared == 2), "not one closed surface without handles"
    assert signed_volume(body.positions_m, body.triangles) > 0.02  # faces out, body-sized
    assert 0.0 <= body.positions_m[:, 1].min() < 0.006  # soles on the floor, none under it
    top = body.positions_m[:, 1].max()
    assert top == pytest.approx(CHARACTERS[name].height_m, abs=0.02)
    a, b, c = (body.positions_m[body.triangles[:, i]] for i in range(3))
    faces = np.cross(b - a, c - a)
    faces /= np.linalg.norm(faces, axis=1, keepdims=True)
    assert np.median(np.einsum("ij,ij->i", faces, body.normals[body.triangles[:, 0]])) > 0.95


def _volume_ratio(body: build.Body, c: Character) -> float:
    return signed_volume(body.positions_m, body.triangles) / c.height_m**3


def test_the_stocky_one_is_broad_and_the_lanky_one_thin(bodies: dict[str, build.Body]) -> None:
    ratio = {n: _volume_ratio(bodies[n], CHARACTERS[n]) for n in ("stocky", "master", "lanky")}
    assert ratio["stocky"] > 1.3 * ratio["master"] > 1.3**2 * ratio["lanky"], ratio


def test_the_face_looks_forward_and_hair_covers_the_back(bodies: dict[str, build.Body]) -> None:
    body, c = bodies["master"], CHARACTERS["master"]
    head_y = kinematics.rest_positions(c.skeleton)[c.skeleton.names.index("Head")][1]
    head = np.flatnonzero(body.positions_m[:, 1] > head_y + 0.03)
    front = head[np.argmax(body.positions_m[head, 2])]
    assert abs(body.positions_m[front, 0]) < 0.015  # the nose, mid-face, toward +Z
    back = head[body.positions_m[head, 2] < np.percentile(body.positions_m[head, 2], 5)]
    np.testing.assert_allclose(
        body.colours[back], np.tile(style.linear(style.HAIR), (len(back), 1))
    )
    assert np.allclose(body.colours[front], style.linear(style.SKIN))


def test_gi_and_belt_colours_are_the_characters(bodies: dict[str, build.Body]) -> None:
    for name in ("master", "stocky"):
        body, kit = bodies[name], style.look(name)
        colours = {tuple(np.round(c, 6)) for c in body.colours}
        assert tuple(np.round(style.linear(kit.gi), 6)) in colours
        assert tuple(np.round(style.linear(kit.belt), 6)) in colours
    assert style.look("master").gi != style.look("stocky").gi
    assert style.look("someone new") == style.look("someone new")  # a stable hue of its own


def test_weights_are_four_per_vertex_summing_to_one_on_neighbouring_joints(
    bodies: dict[str, build.Body],
) -> None:
    body = bodies["master"]
    names = body.skeleton.names
    assert body.weights.dtype == np.float32 and body.joints.shape == (len(body.positions_m), 4)
    assert np.all(body.weights >= 0)
    np.testing.assert_allclose(body.weights.sum(axis=1, dtype=np.float32), 1.0, atol=1e-7)
    left_leg = (body.positions_m[:, 0] > 0.03) & (body.positions_m[:, 1] < 0.8)
    right = [j for j, n in enumerate(names) if n.startswith("Right")]
    used = np.isin(body.joints[left_leg], right) & (body.weights[left_leg] > 0)
    assert not used.any(), "the left leg follows a right-side joint"


def test_neighbours_are_self_parent_and_children() -> None:
    near = weights.neighbours(np.array([-1, 0, 1, 1]))
    assert near.tolist() == [
        [True, True, False, False],
        [True, True, True, True],
        [False, True, True, False],
        [False, True, False, True],
    ]


def _pose(c: Character, bends: dict[str, tuple[str, float]]) -> np.ndarray:
    """``(J, 4, 4)`` world matrices of the rest skeleton with some joints turned."""
    s = c.skeleton
    lrot = quat.identity((s.n_joints,))
    for joint, (axis, deg) in bends.items():
        lrot[s.names.index(joint)] = quat.from_axis_angle(
            np.eye(3)["xyz".index(axis)], np.radians(deg)
        )
    lrot[0] = quat.from_axis_angle([0.0, 1.0, 0.0], 0.7)  # and the whole body turned
    return weights.world_matrices(*kinematics.forward(s, lrot, s.offsets_m))


KICK = {"LeftUpLeg": ("x", -80.0), "LeftLeg": ("x", 60.0), "LeftFoot": ("x", 30.0)}
PUNCH = {"RightArm": ("y", 70.0), "RightForeArm": ("y", 100.0), "Spine1": ("y", 20.0)}


@pytest.mark.parametrize("name", ["master", "kid", "giant"])
def test_the_skin_follows_the_bones_at_the_strike_points(
    bodies: dict[str, build.Body], name: str
) -> None:
    body, c = bodies[name], CHARACTERS[name]
    world = _pose(c, {**KICK, **PUNCH})
    skinned = weights.skin(body.joints, body.weights, body.positions_m, body.inverse_bind, world)
    for joint, idx in body.strike_vertices.items():
        at = world[c.skeleton.names.index(joint), :3, 3]
        assert len(idx) >= 5
        assert np.linalg.norm(skinned[idx] - at, axis=1).max() < 0.03, joint


def _stretch_m(body: build.Body, c: Character, bends: dict[str, tuple[str, float]]) -> float:
    """The most any triangle edge grows in a pose, metres."""
    world = _pose(c, bends)
    skinned = weights.skin(body.joints, body.weights, body.positions_m, body.inverse_bind, world)
    rest = np.linalg.norm(np.diff(body.positions_m[body.triangles], axis=1), axis=2)
    return float((np.linalg.norm(np.diff(skinned[body.triangles], axis=1), axis=2) - rest).max())


def test_bent_elbows_and_knees_stretch_the_skin_smoothly(bodies: dict[str, build.Body]) -> None:
    body, c = bodies["stocky"], CHARACTERS["stocky"]
    assert _stretch_m(body, c, {"LeftLeg": ("x", 90.0)}) < 0.02  # the knee
    assert _stretch_m(body, c, {"RightForeArm": ("y", 110.0)}) < 0.02  # the elbow
    # Linear blend skinning stretches the seat when a thigh swings up for a kick: smoothly,
    # over the blend between hips and thigh, never a torn seam.
    assert _stretch_m(body, c, {"LeftUpLeg": ("x", -90.0)}) < 0.07


def test_the_rest_pose_skins_to_the_rest_surface(bodies: dict[str, build.Body]) -> None:
    body, c = bodies["lanky"], CHARACTERS["lanky"]
    rest = _pose(c, {})
    rest[:, :3, :3] = np.eye(3)
    rest[:, :3, 3] = kinematics.rest_positions(c.skeleton)
    skinned = weights.skin(body.joints, body.weights, body.positions_m, body.inverse_bind, rest)
    np.testing.assert_allclose(skinned, body.positions_m, atol=1e-6)


def test_a_skeleton_that_is_not_humanoid_is_refused_by_name() -> None:
    from sparring.server.body import figure

    c = CHARACTERS["master"]
    odd = Character.__new__(Character)
    object.__setattr__(odd, "name", "odd")
    object.__setattr__(
        odd, "skeleton", type(c.skeleton)(("Root",), np.array([-1]), np.zeros((1, 3)))
    )
    with pytest.raises(ValueError, match="odd: not a humanoid skeleton, missing"):
        figure.Rest(odd)


@pytest.mark.parametrize("name", ["master", "kid", "giant"])
def test_the_coarse_level_of_detail_is_still_one_closed_body_that_follows_the_bones(
    bodies: dict[str, build.Body], name: str
) -> None:
    c = CHARACTERS[name]
    body = build.build(c, lod=1)
    chi, shared = euler(body.positions_m, body.triangles)
    assert chi == 2 and np.all(shared == 2)
    assert 2000 < len(body.positions_m) < 0.6 * len(bodies[name].positions_m)
    world = _pose(c, {**KICK, **PUNCH})
    skinned = weights.skin(body.joints, body.weights, body.positions_m, body.inverse_bind, world)
    for joint, idx in body.strike_vertices.items():
        at = world[c.skeleton.names.index(joint), :3, 3]
        assert len(idx) >= 3 and np.linalg.norm(skinned[idx] - at, axis=1).max() < 0.03, joint
