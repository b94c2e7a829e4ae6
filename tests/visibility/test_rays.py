"""Shadow rays (radiosity.visibility.rays): blocked where a polygon lies between, free elsewhere."""

import numpy as np

from radiosity.scene.format import parse_scene
from radiosity.visibility.rays import Visibility

CAMERA = {"origin": [0.0, 0.0, -5.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0,
          "resolution": [8, 8]}


def test_a_wall_blocks_the_rays_that_cross_it_and_no_other():
    """A unit square at z = 0 between points at z = -1 and z = +1: rays through the square are
    blocked, rays passing beside it (and rays stopping short of it) are not; every query counts."""
    doc = {"camera": CAMERA, "materials": {"l": {"reflectance": [0.5] * 3, "radiance": [1.0] * 3}},
           "polygon": [{"name": "wall", "material": "l",
                        "vertices": [[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]}]}
    vis = Visibility(parse_scene(doc, "wall.toml"))
    rng = np.random.default_rng(0)
    n = 5000
    xy0 = rng.uniform(-1.5, 1.5, (n, 2))
    xy1 = rng.uniform(-1.5, 1.5, (n, 2))
    o = np.c_[xy0, np.full(n, -1.0)]
    t = np.c_[xy1, np.full(n, 1.0)]
    mid = 0.5 * (xy0 + xy1)  # where the segment crosses z = 0
    through = np.all(np.abs(mid) < 0.5 - 1e-3, axis=1)
    beside = np.any(np.abs(mid) > 0.5 + 1e-3, axis=1)
    hit = vis.occluded(o, t)
    assert hit[through].all() and not hit[beside].any()
    short = vis.occluded(o, np.c_[xy1, np.full(n, -0.01)])
    assert not short.any()
    assert vis.rays == 2 * n and vis.batches == 2
