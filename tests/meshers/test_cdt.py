"""Constrained Delaunay triangulation: constraint snapping keeps the outline."""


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
