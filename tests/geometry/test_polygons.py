"""Polygon geometry (radiosity.geometry.polygons): convex decomposition of random simple polygons, area identities."""

import math

import manifold3d
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from helpers import assert_convex_ccw_2d, newell
from radiosity.geometry import polygons as geo

#: Relative tolerance on area sums, as asked of the decomposition.
AREA_RTOL = 1e-9


def _cross_section(polys):
    return manifold3d.CrossSection([np.asarray(p, dtype=float) for p in polys], manifold3d.FillRule.NonZero)


@st.composite
def star_polygons(draw):
    """A star-shaped simple polygon around the origin (sorted distinct angles,
    radii in [0.3, 1]), rotated into a random plane and translated."""
    n = draw(st.integers(3, 14))
    gaps = np.array(draw(st.lists(st.floats(0.05, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    assume(np.diff(np.concatenate([[angles[-1] - 2 * math.pi], angles])).max() < 0.95 * math.pi)
    radii = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    pts2 = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    q = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
    assume(np.linalg.norm(q) > 0.1)
    w, x, y, z = q / np.linalg.norm(q)
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    shift = np.array(draw(st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3)))
    return np.column_stack([pts2, np.zeros(n)]) @ rot.T + shift


def _frame_coordinates(poly3):
    """The polygon in its own 2D frame (u along the first edge), counter-clockwise."""
    frame = geo.plane_frame(newell(poly3), poly3[0], poly3[1] - poly3[0])
    pts = geo.to_2d(poly3, frame)
    assert np.abs((poly3 - frame[0]) @ frame[3]).max() < 1e-9 * geo.diameter(poly3)  # planar input
    assert not geo.contour_self_intersections(pts)  # simple input
    assert geo.signed_area_2d(pts) > 0  # counter-clockwise in its frame
    return pts


PROPERTY_SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])


@PROPERTY_SETTINGS
@given(star_polygons())
def test_convex_pieces_2d_random_star_polygons_area_and_overlap(poly3):
    """For a random simple polygon in a random plane, the pieces returned by
    convex_pieces_2d on its 2D frame coordinates are counter-clockwise
    (positive signed area), their areas add up to the polygon's area within
    1e-9 relative, they do not overlap (their union, computed by manifold3d,
    has the same area within 1e-7 relative: manifold snaps to a ~1e-9 grid, so
    this is done at unit size) and they lie inside the polygon (union minus
    polygon has area below 1e-7 of the polygon's)."""
    pts = _frame_coordinates(poly3)
    area = geo.signed_area_2d(pts)
    pieces = geo.convex_pieces_2d(pts)
    assert pieces
    areas = [geo.signed_area_2d(p) for p in pieces]
    assert min(areas) > 0
    assert sum(areas) == pytest.approx(area, rel=AREA_RTOL)

    lo = pts.min(axis=0)
    size = float(np.ptp(pts, axis=0).max())
    union = _cross_section([(p - lo) / size for p in pieces])
    assert union.area() == pytest.approx(sum(areas) / size ** 2, rel=1e-7)
    outside = union - _cross_section([(pts - lo) / size])
    assert outside.area() <= 1e-7 * area / size ** 2


@PROPERTY_SETTINGS
@given(star_polygons())
def test_convex_pieces_2d_random_star_polygons_convex(poly3):
    """For a random simple polygon in a random plane, every piece returned by
    convex_pieces_2d on its 2D frame coordinates is a convex, simple,
    counter-clockwise polygon: no right turn beyond 1e-9 of its squared size,
    and its turns add up to one full revolution."""
    for p in geo.convex_pieces_2d(_frame_coordinates(poly3)):
        assert_convex_ccw_2d(p)


def test_convex_pieces_2d_cut_through_vertices():
    """convex_pieces_2d cuts "by vertical lines through its vertices": for a
    plus-shaped polygon (the vega-room window mullions, 12 vertices) every
    vertex of every piece has an x coordinate of one of the polygon's vertices
    (within 1e-12 of the size), and the piece areas add up to the exact area
    6784 within 1e-12 relative (the cuts must not move)."""
    plus = np.array([[0, 0], [16, 0], [16, 102], [118, 102], [118, 118], [16, 118], [16, 220],
                     [0, 220], [0, 118], [-102, 118], [-102, 102], [0, 102]], dtype=float)
    plus = plus + [170.0, 200.0]  # as in the scene: coordinates not on a round grid
    pieces = geo.convex_pieces_2d(plus)
    xs = np.unique(plus[:, 0])
    for p in pieces:
        assert_convex_ccw_2d(p)
        gap = np.abs(p[:, 0][:, None] - xs[None, :]).min(axis=1)
        assert gap.max() <= 1e-12 * 220, p
    assert sum(geo.signed_area_2d(p) for p in pieces) == pytest.approx(6784.0, rel=1e-12)


def test_hertel_mehlhorn_pieces_are_convex_cover_the_area_and_are_few():
    """A comb (r reflex vertices) and an annulus: every piece convex and counter-clockwise, on the
    input's vertices only, the areas summing to the polygon's within 1e-12; the comb in at most
    2 r + 4 pieces (Hertel and Mehlhorn: at most four times the fewest, which is at least r / 2 + 1)."""
    teeth = 300
    xs = np.linspace(-1, 1, 2 * teeth + 1)
    top = []
    for k in range(teeth):
        top += [[xs[2 * k], 0.9], [xs[2 * k + 1], 0.9], [xs[2 * k + 1], 0.0], [xs[2 * k + 2], 0.0]]
    comb = np.array([[-1.0, -1.0], [1.0, -1.0]] + top[::-1])
    assert geo.signed_area_2d(comb) > 0
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = (np.c_[np.cos(t), np.sin(t)], [0.4 * np.c_[np.cos(t), -np.sin(t)]])
    for outer, holes in ((comb, []), ring):
        pieces = geo.convex_pieces_hm(outer, holes)
        verts = {tuple(v) for c in [outer] + holes for v in c}
        for p in pieces:
            assert geo.signed_area_2d(p) > 0 and geo.is_convex_2d(p)
            assert all(tuple(v) in verts for v in p)
        area = geo.signed_area_2d(outer) + sum(geo.signed_area_2d(h) for h in holes)
        assert sum(geo.signed_area_2d(p) for p in pieces) == pytest.approx(area, rel=1e-12)
    e = np.roll(comb, -1, axis=0) - comb
    reflex = int(((e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]) < 0).sum())
    assert len(geo.convex_pieces_hm(comb)) <= 2 * reflex + 4


def test_contours_intersect_by_sweep_agrees_with_all_pairs():
    """Contours of 400 and 300 edges (past the all-pairs size): the sweep's answer is the all-pairs
    test's on 30 random pairs, crossing and not."""
    rng = np.random.default_rng(0)
    answers = []
    for _ in range(30):
        t = np.sort(rng.uniform(0, 2 * np.pi, 400))
        a = (1 + 0.3 * rng.random(400))[:, None] * np.c_[np.cos(t), np.sin(t)]
        t2 = np.sort(rng.uniform(0, 2 * np.pi, 300))
        b = rng.uniform(-0.5, 0.5, 2) + rng.uniform(0.2, 1.4) * np.c_[np.cos(t2), np.sin(t2)]
        a1, b1 = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
        brute = bool(geo._segments_cross(a[:, None], a1[:, None], b[None], b1[None]).any())
        assert geo.contours_intersect(a, b) == brute
        answers.append(brute)
    assert any(answers) and not all(answers)
