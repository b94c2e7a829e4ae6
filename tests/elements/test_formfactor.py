"""Form factors against closed forms (Howell's catalogue, Lambert's formula) and a derived occluded case."""

import math

import numpy as np
import pytest

from radiosity.elements.formfactor import element_form_factors, point_polygon, point_to_polygons, quadrature
from radiosity.geometry import polygons as geo
from radiosity.scene.files import box_faces

UP = np.array([[0.0, 0.0, 1.0]])
FLOOR = np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]], float)  # faces +z
ABOVE = np.array([[[0, 0, 1], [0, 1, 1], [1, 1, 1], [1, 0, 1]]], float)  # faces -z, one unit up
SIDE = np.array([[[0, 1, 0], [0, 1, 1], [0, 0, 1], [0, 0, 0]]], float)  # plane x = 0, faces +x


def test_parallel_unit_squares_one_apart():
    """Directly opposed unit squares one unit apart: F = 0.19982 (Howell C-11)."""
    assert element_form_factors(FLOOR, UP, ABOVE, n_points=128)[0] == pytest.approx(0.19982, abs=1e-4)
    # the solver's own 4-point Gauss quadrature on the receiver: within 1 %
    assert element_form_factors(FLOOR, UP, ABOVE)[0] == pytest.approx(0.19982, rel=0.01)


def test_perpendicular_unit_squares_sharing_an_edge():
    """Perpendicular unit squares with a common edge: F = 0.20004 (Howell C-14)."""
    assert element_form_factors(FLOOR, UP, SIDE, n_points=256)[0] == pytest.approx(0.20004, abs=2e-4)
    assert element_form_factors(FLOOR, UP, SIDE)[0] == pytest.approx(0.20004, rel=0.01)


def _corner_rect(a, b, c):
    """Point below the corner of a parallel a x b rectangle at height c (Howell B-3)."""
    A, B = a / c, b / c
    return (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
            + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B))) / (2 * math.pi)


@pytest.mark.parametrize("h", [0.1, 0.5, 2.0, 10.0])
def test_point_under_large_square(h):
    """A differential patch under the centre of a parallel 4 x 4 square: four corner rectangles."""
    sq = np.array([[[-2, -2, h], [-2, 2, h], [2, 2, h], [2, -2, h]]], float)
    f = point_polygon(np.zeros((1, 1, 3)), UP, sq)[0, 0]
    assert f == pytest.approx(4 * _corner_rect(2, 2, h), rel=1e-12)


def test_point_under_disc():
    """A patch on the axis of a parallel disc of radius R at height h: F = R^2 / (R^2 + h^2).

    The disc is a regular 2048-gon of the same area, so the difference is O(N^-2).
    """
    R, h, N = 3.0, 2.0, 2048
    t = -np.linspace(0, 2 * np.pi, N, endpoint=False)  # clockwise from above = counter-clockwise from below
    r = R * math.sqrt(2 * math.pi / (N * math.sin(2 * math.pi / N)))
    disc = np.stack([r * np.cos(t), r * np.sin(t), np.full(N, h)], -1)[None]
    f = point_polygon(np.zeros((1, 1, 3)), UP, disc)[0, 0]
    assert f == pytest.approx(R * R / (R * R + h * h), abs=1e-6)


def test_source_straddling_the_receiver_plane_is_clipped():
    """Only the part of a source above the receiver's tangent plane counts."""
    straddle = np.array([[[0.0, 1, -1], [0.0, 1, 1], [0.0, 0, 1], [0.0, 0, -1]]])  # x = 0, z in [-1, 1], faces +x
    upper = np.array([[[0.0, 1, 0], [0.0, 1, 1], [0.0, 0, 1], [0.0, 0, 0]]])
    pts = np.array([[[0.3, 0.5, 0.0], [0.7, 0.2, 0.0]]])
    a = point_to_polygons(pts, UP, straddle)
    b = point_to_polygons(pts, UP, upper)
    assert np.allclose(a, b, rtol=1e-12) and np.all(a > 0)


def test_back_side_receives_nothing():
    """A point behind a source's plane sees its back: zero."""
    pts = np.array([[[0.5, 0.5, 2.0]]])
    assert point_to_polygons(pts, UP, ABOVE)[0, 0] == 0.0


def test_closed_cube_rows_sum_to_one():
    """In a closed cube each face's form factors to the other five sum to 1."""
    faces = {k: v[::-1] for k, v in box_faces([0, 0, 0], [1, 1, 1]).items()}  # inward-facing
    names = list(faces)
    for r in names:
        recv = faces[r][None]
        n = geo.area_vector(faces[r])
        n = (n / np.linalg.norm(n))[None]
        total = sum(element_form_factors(recv, n, faces[s][None], n_points=96)[0] for s in names if s != r)
        assert total == pytest.approx(1.0, abs=5e-4)


def test_quadrature_integrates_linear_functions():
    """The receiver quadrature integrates linear functions exactly: mean = value at the area centroid."""
    quad = np.array([[[0, 0, 0], [2, 0, 0], [2.5, 1.5, 0], [0.2, 1, 0]]], float)
    tri = np.array([[[0, 0, 0], [2, 0, 0], [0.5, 1, 0], [0.5, 1, 0]]], float)
    pent = geo.pad_polygons([np.array([[0, 0, 0], [2, 0, 0], [2.6, 1, 0], [1, 2, 0], [-0.5, 1, 0]], float)])[0]
    rng = np.random.default_rng(0)
    for poly in (quad, tri, pent):
        p, w = quadrature(poly)
        c = rng.normal(size=3)

        def f(x, c=c):
            return c[0] + c[1] * x[..., 0] + c[2] * x[..., 1]

        assert w.sum() == pytest.approx(1.0, abs=1e-12)
        assert (w * f(p)).sum() == pytest.approx(float(f(geo.polygon_centroids(poly))[0]), rel=1e-12, abs=1e-12)


def test_pair_form_factors_by_index_match_the_gathered_arrays():
    """The pair kernels index the receivers' points and the sources' polygons: the same numbers as
    the materialized per-pair arrays (unit squares in random placements, a third of them cut by
    the receiver's tangent plane), and Howell's parallel squares through the index path."""
    from radiosity.elements.formfactor import pair_element_form_factors, pair_point_form_factors

    rng = np.random.default_rng(5)
    n = 40
    srcs = np.concatenate([ABOVE, SIDE, FLOOR + [0, 0, 1.0]])
    src_polys = np.stack([srcs[k % 3] + rng.normal(scale=0.3, size=3) for k in range(n)])
    recv = np.stack([FLOOR[0] + rng.normal(scale=0.1, size=3) * [1, 1, 0] for _ in range(n)])
    nrm = np.repeat(UP, n, axis=0)
    qp, qw = quadrature(recv)
    rows, src = rng.integers(0, n, 300), rng.integers(0, n, 300)
    got = pair_element_form_factors(qp, qw, nrm, rows, src_polys, src)
    want = element_form_factors(recv[rows], nrm[rows], src_polys[src])
    assert np.allclose(got, want, rtol=0, atol=1e-15) and (got > 0).mean() > 0.5
    pts = qp[:, :2]
    got = pair_point_form_factors(pts, nrm, rows, src_polys, src)
    assert np.array_equal(got, point_to_polygons(pts[rows], nrm[rows], src_polys[src]))
    assert pair_element_form_factors(*quadrature(FLOOR), UP, [0], ABOVE, [0])[0] == pytest.approx(0.19982, abs=2e-3)
