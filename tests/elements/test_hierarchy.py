"""The element hierarchy: areas, subdivision, copies."""

import numpy as np
import pytest

from radiosity.elements.hierarchy import Hierarchy


def test_hierarchy_area_of_small_element_far_from_origin():
    """Minimal reproduction of the area bug: a right triangle with legs of 2e-3 mm at
    (365, 0, 354) mm has area 2e-6 mm^2; the hierarchy stores 2.0000007e-6 (3.4e-7 off), and
    its midpoint children sum to 1.9999934e-6, so strict mode's check_children raises on
    ``subdivide``."""
    p0 = np.array([365.0, 0.0, 354.0])
    h = Hierarchy()
    h.add(np.array([[p0, p0 + [0.0, 0.0, 2e-3], p0 + [2e-3, 0.0, 0.0]]]), np.array([0]))
    assert h.area[0] == pytest.approx(2e-6, rel=1e-9, abs=0)
    h.subdivide([0])
    assert h.area[1:h.n].sum() == pytest.approx(2e-6, rel=1e-9, abs=0)


def test_a_copy_is_independent():
    """Subdividing a copy leaves the original as it was (the solver refines a copy of a mesh)."""
    h = Hierarchy()
    h.add(np.array([[[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]]), np.array([0]))
    c = h.copy()
    c.subdivide([0])
    assert h.n == 1 and h.n_children[0] == 0 and c.n == 5 and c.n_children[0] == 4
    assert c.area[1:5].sum() == pytest.approx(h.area[0], rel=1e-12)
    c.verts[0] += 1.0
    assert h.verts[0, 0, 0] == 0.0
