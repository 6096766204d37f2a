"""What each character wears, and the colour of every vertex (gi, belt, skin, hair, eyes).

Colours are sRGB hex as people write them; ``linear`` converts for glTF, whose vertex
colours are linear. Each character's gi has a hue of its own (the browser tests find a
fighter on screen by it), none near the viewer's cyan head marker or green target.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sparring.server.body.shapes import Array, Solid

SKIN = "#c8946c"
HAIR = "#241a14"
EYES = "#120d0a"


@dataclass(frozen=True)
class Look:
    gi: str
    belt: str


LOOKS = {
    "master": Look("#d4531c", "#15120f"),  # the viewer's orange uniform, black belt
    "stocky": Look("#b51d2e", "#f2efe6"),
    "lanky": Look("#2747c4", "#8a5a2b"),
    "longlegs": Look("#b02490", "#15120f"),
    "giant": Look("#6a34c2", "#c8a13a"),
    "kid": Look("#d9a318", "#2747c4"),
}


def look(name: str) -> Look:
    """A character's look; an unknown character gets a hue from its name."""
    if name in LOOKS:
        return LOOKS[name]
    hue = (zlib.crc32(name.encode()) % 360) / 360.0
    return Look(_hex(_hsv(hue, 0.8, 0.78)), "#15120f")


def _hsv(h: float, s: float, v: float) -> Array:
    k = (np.array([5.0, 3.0, 1.0]) + h * 6.0) % 6.0
    return v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def _hex(rgb: Array) -> str:
    return "#" + "".join(f"{round(float(c) * 255):02x}" for c in rgb)


def srgb(colour: str) -> Array:
    """``(3,)`` sRGB components in 0..1 of ``#rrggbb``."""
    return np.array([int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


def linear(colour: str) -> Array:
    """``(3,)`` linear-light components of ``#rrggbb`` (the sRGB transfer undone)."""
    c = srgb(colour)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def paint(
    solids: list[Solid], vertices: Array, nearest: NDArray[np.int64], belt_y_m: tuple[float, float],
    kit: Look,
) -> Array:  # fmt: skip
    """``(V, 3)`` linear colours: each vertex dressed as its nearest solid says."""
    names = np.array(["gi"] * len(vertices), dtype=object)
    for i, s in enumerate(solids):
        mine = nearest == i
        names[mine] = s.paint
        if s.split < 1.0:
            past = mine & (s.along(vertices) > s.split)
            names[past] = s.paint_after
    y = vertices[:, 1]
    names[(names == "gi") & (y > belt_y_m[0]) & (y < belt_y_m[1])] = "belt"
    head = next(s for s in solids if s.paint == "head")
    names[names == "head"] = _head(head, vertices[names == "head"])
    table = {"gi": kit.gi, "belt": kit.belt, "skin": SKIN, "hair": HAIR, "eyes": EYES}
    out = np.empty((len(vertices), 3))
    for name, colour in table.items():
        out[names == name] = linear(colour)
    return out


def _head(skull: Solid, p: Array) -> NDArray[np.object_]:
    """Face in front, hair behind and on top, two eyes: the gaze reads from any side."""
    n = (p - skull.a) / skull.size
    out = np.where((n[:, 2] < 0.2) | (n[:, 1] > 0.62), "hair", "skin").astype(object)
    out[n[:, 1] < -0.55] = "skin"  # under the jaw
    for side in (-1.0, 1.0):
        eye = np.array([side * 0.38, 0.12, 0.9])
        out[np.linalg.norm(n - eye, axis=1) < 0.13] = "eyes"
    return out
