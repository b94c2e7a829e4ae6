"""Randomized rooms of boxes, for scaling benchmarks and tests: layouts nobody tuned for.

:func:`boxes_room` draws a room from a seed: ``n`` boxes (five faces each: they stand on the
floor) of random footprints, heights and rotations about the vertical, either one per cell of a
grid or scattered where they fit, never touching; in a room of fixed size (``dense``: the boxes
crowd as their number grows) or one that grows with them (``sparse``: about 1 m^2 of floor per
box); lit by one or several 1 m^2 ceiling lights. :func:`layout_of_seed` picks those choices from
the seed alone, so that a handful of seeds covers every combination.

Lengths are in millimetres; the result is scene data for :func:`radiosity.scene.format.parse_scene`
(``7 + 5 n`` polygons for one light, ``6 + lights + 5 n`` in general).
"""

from __future__ import annotations

import math

import numpy as np

ROOM = (10000.0, 3000.0, 10000.0)  # x, y (up), z
ARRANGEMENTS = ("grid", "scattered")
DENSITIES = ("dense", "sparse")


def walls(X, Y, Z):
    """The six white walls of an ``X x Y x Z`` room (y up) facing in, as scene polygons."""
    quads = [
        ("floor", [[X, 0, 0], [0, 0, 0], [0, 0, Z], [X, 0, Z]]),
        ("ceiling", [[X, Y, 0], [X, Y, Z], [0, Y, Z], [0, Y, 0]]),
        ("back", [[X, 0, Z], [0, 0, Z], [0, Y, Z], [X, Y, Z]]),
        ("front", [[0, 0, 0], [X, 0, 0], [X, Y, 0], [0, Y, 0]]),
        ("left", [[0, 0, Z], [0, 0, 0], [0, Y, 0], [0, Y, Z]]),
        ("right", [[X, 0, 0], [X, 0, Z], [X, Y, Z], [X, Y, 0]]),
    ]
    return [{"name": k, "material": "white", "vertices": v} for k, v in quads]


def ceiling_light(name, cx, cz, h, Y):
    """A square light of half-width ``h`` centred at ``(cx, cz)``, 1 mm under a ceiling at ``Y``."""
    return {"name": name, "material": "lamp", "vertices": [
        [cx + h, Y - 1, cz - h], [cx + h, Y - 1, cz + h], [cx - h, Y - 1, cz + h], [cx - h, Y - 1, cz - h]]}


def layout_of_seed(seed):
    """``(arrangement, density, lights)`` of a seed: the arrangement alternates, the density every
    second seed, and every third seed has one light (the others 2 to 8, drawn from the seed)."""
    lights = 1 if seed % 3 == 0 else int(np.random.default_rng([seed, 1]).integers(2, 9))
    return ARRANGEMENTS[seed % 2], DENSITIES[(seed // 2) % 2], lights


def boxes_room(n, seed=0, *, arrangement=None, density=None, lights=None, resolution=128):
    """Scene data of a room with ``n`` boxes drawn from ``seed`` (choices left None come from
    :func:`layout_of_seed`).

    Each box's footprint sides are 0.3 to 0.6 of its cell (``grid``: one box per cell of a
    ``ceil(sqrt n)`` grid, placed anywhere in the cell where it stays inside; ``scattered``: cells
    of the same size only set the scale, the boxes are thrown at random and kept where their
    bounding circles keep a gap), its height 0.2 to 1.2 m, its rotation about the vertical 0 to
    360 degrees.
    """
    a0, d0, l0 = layout_of_seed(seed)
    arrangement, density, lights = arrangement or a0, density or d0, lights or l0
    if arrangement not in ARRANGEMENTS or density not in DENSITIES:
        raise ValueError(f"arrangement must be one of {ARRANGEMENTS}, density one of {DENSITIES}")
    rng = np.random.default_rng(seed)
    X, Y, Z = ROOM
    if density == "sparse":
        X = Z = max(ROOM[0], 1000.0 * math.sqrt(n))
    g = max(1, math.ceil(math.sqrt(n)))
    cell = X / g
    boxes, placed = [], []
    for k in range(n):
        size = rng.uniform(0.3, 0.6, 2) * cell
        height = rng.uniform(200.0, 1200.0)
        angle = rng.uniform(0.0, 360.0)
        r = 0.5 * math.hypot(*size)  # the footprint's bounding circle
        if arrangement == "grid":
            i, j = divmod(k, g)
            slack = max(0.0, 0.5 * cell - r)
            cx = (i + 0.5) * cell + rng.uniform(-slack, slack)
            cz = (j + 0.5) * cell + rng.uniform(-slack, slack)
        else:
            for _ in range(200):
                cx, cz = rng.uniform(r, X - r), rng.uniform(r, Z - r)
                if all(math.hypot(cx - px, cz - pz) > r + pr + 0.02 * cell for px, pz, pr in placed):
                    break
            else:  # no room left at this size: shrink the box until it fits somewhere
                size *= 0.5
                r *= 0.5
                cx, cz = rng.uniform(r, X - r), rng.uniform(r, Z - r)
                if not all(math.hypot(cx - px, cz - pz) > r + pr for px, pz, pr in placed):
                    continue
            placed.append((cx, cz, r))
        boxes.append({"name": f"box{k}", "material": "grey", "center": [cx, height / 2, cz],
                      "size": [float(size[0]), height, float(size[1])], "rotate_y": angle,
                      "faces": ["top", "left", "right", "front", "back"]})
    t = math.ceil(math.sqrt(lights))
    cells = rng.permutation(t * t)[:lights]
    lamps = [ceiling_light("light" if lights == 1 else f"light{k}", (c // t + 0.5) * X / t, (c % t + 0.5) * Z / t,
                           500.0, Y) for k, c in enumerate(cells)]
    return {"description": f"{n} boxes ({arrangement}, {density}, {lights} light{'s' if lights > 1 else ''}), "
                           f"seed {seed}",
            "camera": {"origin": [X / 2, 1600.0, 0.02 * Z], "target": [X / 2, 800.0, Z / 2], "up": [0, 1, 0],
                       "fov": 60.0, "resolution": [resolution, resolution]},
            "materials": {"white": {"reflectance": [0.7, 0.7, 0.7]}, "grey": {"reflectance": [0.5, 0.45, 0.4]},
                          "lamp": {"reflectance": [0.7, 0.7, 0.7], "radiance": [20.0, 20.0, 20.0]}},
            "polygon": walls(X, Y, Z) + lamps, "box": boxes}
