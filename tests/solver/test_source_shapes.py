"""Leaf sources gathered with their direct light's variation (radiosity.solver.source_shapes)."""

import numpy as np
import pytest

from radiosity.elements.formfactor import pair_point_form_factors, polygon_vertex_counts
from radiosity.geometry.polygons import polygon_area_vectors, polygon_centroids
from radiosity.meshers import build_mesh
from radiosity.scene.format import parse_scene
from radiosity.solver.gather import node_radii
from radiosity.solver.source_shapes import SHAPE_DEPTH, SourceShapes, leaf_parts
from radiosity.visibility.backprojection import direct_irradiance

CAMERA = {"origin": [1.0, 0.5, -2.0], "target": [1.0, 0.5, 2.0], "up": [0.0, 1.0, 0.0], "fov": 60.0,
          "resolution": [16, 16]}
RHO = 0.7


def _crease():
    """A 2 x 2 ceiling (y = 1, facing down) meeting a 2 x 1 back wall (z = 2, facing -z) in a
    crease, and a 0.4 x 0.4 lamp 2 cm below the ceiling, facing down: the wall gets no direct
    light above the lamp's plane and grazing light just below it."""
    doc = {"camera": CAMERA,
           "materials": {"white": {"reflectance": [RHO] * 3},
                         "lamp": {"reflectance": [0.0] * 3, "radiance": [5.0, 5.0, 5.0]}},
           "polygon": [{"name": "ceiling", "material": "white",
                        "vertices": [[0, 1, 0], [2, 1, 0], [2, 1, 2], [0, 1, 2]]},
                       {"name": "back", "material": "white",
                        "vertices": [[0, 0, 2], [0, 1, 2], [2, 1, 2], [2, 0, 2]]},
                       {"name": "lamp", "material": "lamp",
                        "vertices": [[0.8, 0.98, 1.2], [1.2, 0.98, 1.2], [1.2, 0.98, 1.6], [0.8, 0.98, 1.6]]}]}
    return parse_scene(doc, "crease.toml")


def _area(p):
    return np.linalg.norm(polygon_area_vectors(p), axis=1)


@pytest.mark.parametrize("k, expect", [(3, (4, 16)), (4, (4, 16)), (5, (5, 20))])
def test_a_leafs_parts_tile_it(k, expect):
    """One and two midpoint subdivisions of a convex polygon give 4 and 16 parts (a triangle or a
    quadrilateral), 5 and 20 (a pentagon), whose areas sum to the polygon's within 1e-12, and whose
    area-weighted centroids are the polygon's."""
    t = 2 * np.pi * np.arange(k) / k
    poly = np.c_[np.cos(t), 0.3 * np.sin(t), np.zeros(k)]
    verts = np.concatenate([poly, poly[-1:].repeat(5 - k, 0)])[None]  # padded to 5
    a0 = _area(verts)[0]
    c0 = polygon_centroids(verts)[0]
    for levels, n in zip((1, 2), expect):
        parts, count = leaf_parts(verts, levels)
        assert count[0] == n
        p = parts[0, :n]
        a = _area(p)
        assert a.sum() == pytest.approx(a0, rel=1e-12) and a.min() > 0
        assert np.allclose((polygon_centroids(p) * a[:, None]).sum(0) / a.sum(), c0, atol=1e-12)


def _wall_shapes():
    s = _crease()
    h = build_mesh(s, "uniform").hierarchy
    names = [x.name for x in s.surfaces]
    wall = int(h.leaves[h.surface[h.leaves] == names.index("back")][0])
    ceiling = int(h.leaves[h.surface[h.leaves] == names.index("ceiling")][0])
    # the wall's radiosity from its direct light alone, over 4,096 parts: the converged reference
    fine, cnt = leaf_parts(h.verts[[wall]], 6)
    fine = fine[0, :cnt[0]]
    nw = np.repeat(h.normal[[wall]], len(fine), 0)
    ed = direct_irradiance(s, polygon_centroids(fine), nw, np.full(len(fine), h.surface[wall]))
    a = _area(fine)
    B = np.zeros((h.n, 3))
    B[wall] = RHO * (a[:, None] * ed).sum(0) / a.sum()
    # both leaves in contact with their receivers (the crease): the deepest parts
    shapes = SourceShapes(s, h, [wall, ceiling], [1e9, 1e9], B, np.ones(h.n), node_radii(h))
    return s, h, wall, ceiling, shapes, fine, RHO * ed, B


def test_every_cut_through_a_leafs_parts_keeps_its_mean_and_only_varying_leaves_get_parts():
    """The wall, in contact with its receivers, gets SHAPE_DEPTH levels of parts (4, 16, 64, ...),
    each level tiling it; the first parts' deviations have zero area-weighted mean (the
    leaf's power is unchanged) and an inner part's deviation is its children's mean, so every cut
    through the tree keeps the mean, within 1e-12. The ceiling gets no direct light at all and
    gets no parts."""
    _, h, wall, ceiling, shapes, _, _, _ = _wall_shapes()
    assert list(shapes.leaves) == [wall]
    assert shapes.nfirst[ceiling] == 0 and shapes.nfirst[wall] == 4
    assert len(shapes) == sum(4 ** (k + 1) for k in range(SHAPE_DEPTH))
    a, d = shapes.area, shapes.delta
    level = np.zeros(len(shapes), int)
    for k in range(len(shapes)):
        for c in range(shapes.child[k], shapes.child[k] + shapes.nchild[k]):
            level[c] = level[k] + 1
    for lv in range(SHAPE_DEPTH):
        sel = level == lv
        assert sel.sum() == 4 ** (lv + 1)
        assert a[sel].sum() == pytest.approx(h.area[wall], rel=1e-12)
    top = level == 0
    assert np.abs((a[top, None] * d[top]).sum(0)).max() <= 1e-12 * (a[top, None] * np.abs(d[top])).sum()
    inner = np.flatnonzero(shapes.nchild > 0)
    assert len(inner) == sum(4 ** (k + 1) for k in range(SHAPE_DEPTH - 1))
    for k in inner:
        kids = np.arange(shapes.child[k], shapes.child[k] + shapes.nchild[k])
        assert np.allclose(d[k], (a[kids, None] * d[kids]).sum(0) / a[kids].sum(), rtol=1e-12, atol=1e-15)
        assert a[kids].sum() == pytest.approx(a[k], rel=1e-12)


def test_points_near_the_crease_gather_the_walls_light_as_a_converged_reference_does():
    """Points of the ceiling near the crease gather the wall's light (its direct light reflected)
    from its mean alone badly: the kernel peaks at the wall's top, where the lamp's grazing light
    is weakest, and further off the wall's bright middle is what it sees. Against a converged
    reference (4,096 parts, each with its exact direct light), the wall's parts take the error to
    at most 0.65 of the mean's at every point, and within 10 % from 5 cm off the crease on
    (measured, mean -> parts: +38 % -> +23 % at 3 cm, +262 % -> +10 % at 5 cm, -29 % -> -4 % at
    10 cm, -33 % -> -3 % at 50 cm)."""
    s, h, wall, ceiling, shapes, fine, b_fine, B = _wall_shapes()
    nrm = np.array([[0.0, -1.0, 0.0]])
    counts = polygon_vertex_counts(fine)
    for x, bound in (([1.0, 1.0, 1.97], None), ([0.3, 1.0, 1.95], 0.1), ([1.0, 1.0, 1.9], 0.1), ([1.0, 1.0, 1.5], 0.1)):
        x = np.array([x])
        f_fine = pair_point_form_factors(x[:, None, :], nrm, np.zeros(len(fine), int), fine, np.arange(len(fine)),
                                         counts)[:, 0]
        truth = (f_fine * b_fine[:, 0]).sum()
        f = pair_point_form_factors(x[:, None, :], nrm, [0], h.verts, [wall])[0, 0]
        mean_only = f * B[wall, 0]
        assert shapes.near(x, 0.0, [wall])[0]
        with_parts = mean_only + shapes.point_terms(x, nrm, [0], [wall], [1.0], 1)[0, 0]
        err_mean, err_parts = abs(mean_only / truth - 1), abs(with_parts / truth - 1)
        assert err_mean > 0.2
        assert err_parts <= 0.65 * err_mean
        if bound is not None:
            assert err_parts <= bound
