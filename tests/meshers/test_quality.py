"""Mesh quality: an element is judged by its best triangulation."""

import math

import numpy as np
import pytest

from radiosity.meshers.quality import element_quality, mesh_quality


def test_quality_of_a_thin_strip_is_its_diagonal_angle():
    """The sliver statistics judge a polygon by its best triangulation: a 1 x 10 rectangle
    (four right angles) has the angle atan(1/10) = 5.71 degrees of its diagonal; a triangle
    keeps its own angles (30, 60, 90) and radius ratio 2 r / R = sqrt(3) - 1 = 0.732."""
    from radiosity.elements.hierarchy import Hierarchy

    h = Hierarchy(width=4, capacity=8)
    strip = [[0, 0, 0], [10, 0, 0], [10, 1, 0], [0, 1, 0]]
    tri = [[0, 0, 0], [math.sqrt(3), 0, 0], [0, 1, 0], [0, 1, 0]]  # padded to 4 vertices
    h.add(np.array([strip, tri], dtype=float), np.array([0, 0]))
    amin, amax, rr = element_quality(h, [0, 1])
    assert amin[0] == pytest.approx(math.degrees(math.atan(0.1)), abs=1e-9)
    assert amax[0] == pytest.approx(90.0, abs=1e-9)
    assert amin[1] == pytest.approx(30.0, abs=1e-9) and amax[1] == pytest.approx(90.0, abs=1e-9)
    assert rr[1] == pytest.approx(math.sqrt(3) - 1, abs=1e-9)
    q = mesh_quality(h, [0, 1])
    assert q["slivers"]["min_angle_lt_10"]["count"] == 1
    assert q["slivers"]["min_angle_lt_10"]["area_fraction"] == pytest.approx(10 / (10 + math.sqrt(3) / 2))
