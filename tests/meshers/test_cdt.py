"""Constrained Delaunay triangulation: constraint snapping keeps the outline."""

import math

import numpy as np
import pytest

from helpers import polygon_area_2d


def test_pslg_snapping_keeps_outline_corners():
    """Minimal reproduction of the snapping bug: a unit square and one constraint segment
    ending on its right edge 1e-6 below the corner (1, 1), snapped within 1e-5. The corner
    must survive (it is the outline's); the library keeps the cut point (1, 1 - 1e-6) instead,
    and the square's triangulation then misses 5e-7 of its area."""
    import triangle

    from radiosity.meshers.cdt import split_segments

    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    segs = np.concatenate([np.stack([sq, np.roll(sq, -1, axis=0)], axis=1),
                           np.array([[[0.5, 0.5], [1.0, 1.0 - 1e-6]]])])
    verts, edges = split_segments(segs, 1e-5)
    out = triangle.triangulate({"vertices": verts, "segments": edges}, "p")
    area = sum(abs(polygon_area_2d(out["vertices"][t])) for t in out["triangles"])
    assert max(np.linalg.norm(verts - c, axis=1).min() for c in sq) == 0.0, verts  # every corner kept
    assert area == pytest.approx(1.0, rel=1e-12)


def test_close_pairs_are_every_pair_within_eps_once():
    """The x-sweep finds exactly the pairs a brute-force distance test finds, each once, sorted."""
    from radiosity.meshers.cdt import close_pairs

    rng = np.random.default_rng(2)
    p = np.round(rng.random((400, 2)) * 40) / 40  # many exact repeats and near neighbours
    eps = 0.03
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d <= eps, k=1))
    got = close_pairs(p, eps)
    assert got.tolist() == sorted(map(list, zip(i.tolist(), j.tolist()))) and len(got) > 100
    assert close_pairs(np.zeros((0, 2)), eps).shape == (0, 2)


def test_split_segments_cuts_crossings_and_t_junctions():
    """Two crossing diagonals of the unit square and a segment ending on its bottom edge: every
    segment is cut where another crosses or ends on it, and the pieces keep the total length."""
    from radiosity.meshers.cdt import split_segments

    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    segs = np.concatenate([np.stack([sq, np.roll(sq, -1, axis=0)], axis=1),
                           np.array([[[0, 0], [1, 1]], [[1, 0], [0, 1]], [[0.25, 0.0], [0.25, 0.5]]])])
    verts, edges = split_segments(segs, 1e-9)
    length = np.linalg.norm(verts[edges[:, 0]] - verts[edges[:, 1]], axis=1).sum()
    assert length == pytest.approx(4 + 2 * math.sqrt(2) + 0.5, rel=1e-12)
    for q in ([0.5, 0.5], [0.25, 0.0], [0.25, 0.25]):  # crossing, T-junction, crossing with a diagonal
        assert np.linalg.norm(verts - q, axis=1).min() < 1e-12, q
    assert len(verts) == 4 + 3 + 1  # corners, the three cut points, the free end (0.25, 0.5)
