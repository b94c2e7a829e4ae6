"""Form factors: Lambert's contour formula, point to polygon, and element to element.

The point-to-polygon form factor of a differential area at ``x`` with normal
``n`` to a polygon ``P`` is exact (Lambert 1760; Baum, Rushmeier and Winget
1989):

    F(x -> P) = 1 / (2 pi) * sum_k theta_k * n . (r_k x r_k+1) / |r_k x r_k+1|

with ``r_k = p_k - x`` and ``theta_k`` the angle between ``r_k`` and
``r_k+1``. Only the part of ``P`` in front of ``x``'s tangent plane counts,
so ``P`` is clipped to it first; a point behind ``P``'s plane sees its back
and receives nothing (one-sided polygons).

Element-to-element form factors average ``F(x -> P_j)`` over quadrature
points ``x`` on the receiver ``i`` (see :func:`quadrature`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from radiosity.geometry import polygons as geo


def point_polygon(points, normals, polys):
    """Unoccluded point-to-polygon form factors (polygons already clipped).

    Parameters
    ----------
    points : (m, q, 3) float
        Receiver points.
    normals : (m, 3) float
        Unit receiver normal (one per row, shared by its ``q`` points).
    polys : (m, V, 3) float
        Padded source polygons, counter-clockwise seen from their front.

    Returns
    -------
    (m, q) float, non-negative
    """
    # component-wise (m, q, V) arrays: several times faster than np.cross / einsum on (..., 3)
    nxt = np.roll(polys, -1, axis=1)
    rx, ry, rz = (polys[:, None, :, k] - points[:, :, None, k] for k in range(3))
    sx, sy, sz = (nxt[:, None, :, k] - points[:, :, None, k] for k in range(3))
    cx = ry * sz - rz * sy
    cy = rz * sx - rx * sz
    cz = rx * sy - ry * sx
    cn = np.sqrt(cx * cx + cy * cy + cz * cz)
    theta = np.arctan2(cn, rx * sx + ry * sy + rz * sz)
    nx, ny, nz = (normals[:, k, None, None] for k in range(3))
    proj = cx * nx + cy * ny + cz * nz
    ok = cn > 1e-300
    term = np.where(ok, theta * proj / np.where(ok, cn, 1.0), 0.0)
    f = -term.sum(axis=-1) / (2.0 * np.pi)
    return np.maximum(f, 0.0)


def point_to_polygons(points, normals, polys, counts=None):
    """Point-to-polygon form factors with clipping to each point's tangent plane.

    Parameters
    ----------
    points : (m, q, 3) float
        Receiver points; all ``q`` points of a row share one tangent plane.
    normals : (m, 3) float
    polys : (m, V, 3) float
        Padded convex source polygons.
    counts : (m,) int, optional
        Their vertex counts (:func:`polygon_vertex_counts`, computed when not given).

    Returns
    -------
    (m, q) float
    """
    m = len(points)
    return pair_point_form_factors(points, normals, np.arange(m), polys, np.arange(m), counts)


def pair_point_form_factors(points, normals, rows, polys, src, counts=None):
    """:func:`point_to_polygons` over pairs given by index: pair ``k`` takes the points
    ``points[rows[k]]`` and the source ``polys[src[k]]`` (nothing is copied per pair).

    Parameters
    ----------
    points : (P, q, 3) float
        Receiver points; the ``q`` points of a row share one tangent plane.
    normals : (P, 3) float
    rows : (m,) int
    polys : (N, V, 3) float
        Padded convex source polygons.
    src : (m,) int
    counts : (N,) int, optional
        The polygons' vertex counts.

    Returns
    -------
    (m, q) float
    """
    points, normals, polys = (np.ascontiguousarray(a, dtype=np.float64) for a in (points, normals, polys))
    nv = polygon_vertex_counts(polys) if counts is None else counts
    out = np.empty((len(rows), points.shape[1]))
    _pair_ff(points, normals, np.asarray(rows, dtype=np.int64), polys, np.asarray(nv, dtype=np.int64),
             np.asarray(src, dtype=np.int64), np.ones((1, points.shape[1])), False, out)
    return out


def pair_element_form_factors(qpoints, qweights, normals, rows, polys, src, counts=None):
    """Element-to-element form factors over pairs given by index: pair ``k`` averages the
    point-to-polygon form factor to ``polys[src[k]]`` over the quadrature ``qpoints[rows[k]]``
    with weights ``qweights[rows[k]]`` (zero-weight points are skipped).

    Parameters
    ----------
    qpoints : (P, C, 3) float
        Receivers' quadrature points (:func:`quadrature`).
    qweights : (P, C) float
    normals : (P, 3) float
    rows, src : (m,) int
    polys : (N, V, 3) float
    counts : (N,) int, optional

    Returns
    -------
    (m,) float
    """
    qpoints, qweights, normals, polys = (np.ascontiguousarray(a, dtype=np.float64)
                                         for a in (qpoints, qweights, normals, polys))
    nv = polygon_vertex_counts(polys) if counts is None else counts
    out = np.empty((len(rows), 1))
    _pair_ff(qpoints, normals, np.asarray(rows, dtype=np.int64), polys, np.asarray(nv, dtype=np.int64),
             np.asarray(src, dtype=np.int64), qweights, True, out)
    return out[:, 0]


@njit(nogil=True, cache=True)
def clip_to_plane(src, cnt_in, o0, o1, o2, n0, n1, n2, dst):  # pragma: no cover - compiled
    """Sutherland-Hodgman of the first ``cnt_in`` rows of ``src`` (a padded convex polygon) to
    ``n . (x - o) >= 0`` (each edge gives its start if inside, then its crossing), into ``dst``
    padded by its last vertex to its full width; returns the count before padding (under 3:
    nothing left)."""
    c = 0
    W = len(dst)
    for a in range(cnt_in):
        b = a + 1 if a + 1 < cnt_in else 0
        da = (src[a, 0] - o0) * n0 + (src[a, 1] - o1) * n1 + (src[a, 2] - o2) * n2
        db = (src[b, 0] - o0) * n0 + (src[b, 1] - o1) * n1 + (src[b, 2] - o2) * n2
        if da >= 0 and c < W:
            dst[c, 0], dst[c, 1], dst[c, 2] = src[a, 0], src[a, 1], src[a, 2]
            c += 1
        if (da >= 0) != (db >= 0) and c < W:
            t = da / (da - db)
            for j in range(3):
                dst[c, j] = src[a, j] + t * (src[b, j] - src[a, j])
            c += 1
    if c >= 1:
        for r in range(c, W):
            dst[r, 0], dst[r, 1], dst[r, 2] = dst[c - 1, 0], dst[c - 1, 1], dst[c - 1, 2]
    return c


@njit(nogil=True, cache=True)
def contour(buf, cnt, x, y, z, nx, ny, nz):  # pragma: no cover - compiled
    """Lambert's contour sum: the form factor from the point ``(x, y, z)`` with normal ``n`` to
    the clipped polygon ``buf[:cnt]``."""
    if cnt < 3:
        return 0.0
    s = 0.0
    for e in range(cnt):
        e1 = e + 1 if e + 1 < cnt else 0
        rx, ry, rz = buf[e, 0] - x, buf[e, 1] - y, buf[e, 2] - z
        sx, sy, sz = buf[e1, 0] - x, buf[e1, 1] - y, buf[e1, 2] - z
        cx = ry * sz - rz * sy
        cy = rz * sx - rx * sz
        cz = rx * sy - ry * sx
        cn = np.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > 1e-300:
            s += np.arctan2(cn, rx * sx + ry * sy + rz * sz) * (cx * nx + cy * ny + cz * nz) / cn
    return max(-s * (1.0 / (2.0 * np.pi)), 0.0)


@njit(nogil=True, cache=True)
def _pair_ff(points, normals, rows, polys, nv, src, weights, weighted, out):  # pragma: no cover - compiled
    """The loop behind the pair form factors: clip pair ``k``'s source to the tangent plane at
    its first point (keeping ``n . (x - p0) >= 0``, Sutherland-Hodgman), then Lambert's contour
    sum at each point. ``weighted``: ``out[k, 0]`` is the weighted sum over the points
    (``weights[rows[k]]``, zero weights skipped); otherwise ``out[k, a]`` is point ``a``'s form
    factor. Compiled (numba, no GIL held): callers split large pair sets over threads."""
    q = points.shape[1]
    V = polys.shape[1]
    buf = np.empty((V + 1, 3))
    for k in range(len(rows)):
        r, j = rows[k], src[k]
        nx, ny, nz = normals[r, 0], normals[r, 1], normals[r, 2]
        cnt = clip_to_plane(polys[j], nv[j], points[r, 0, 0], points[r, 0, 1], points[r, 0, 2], nx, ny, nz, buf)
        total = 0.0
        for a in range(q):
            if weighted and weights[r, a] <= 0.0:
                continue
            f = contour(buf, cnt, points[r, a, 0], points[r, a, 1], points[r, a, 2], nx, ny, nz)
            if weighted:
                total += weights[r, a] * f
            else:
                out[k, a] = f
        if weighted:
            out[k, 0] = total


GAUSS2 = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])
#: degree-2 triangle rule: barycentric (1/6, 1/6, 2/3) and permutations, equal weights
TRI3 = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


def quadrature(verts):
    """Quadrature points and weights of padded convex polygons.

    Quadrilaterals: the 2 x 2 Gauss-Legendre rule through their bilinear map
    (weights from its Jacobian). Triangles: the degree-2 three-point rule.
    Other polygons: the centroids of their midpoint-subdivision children,
    weighted by area.

    Parameters
    ----------
    verts : (m, V, 3) float

    Returns
    -------
    points : (m, C, 3) float
    weights : (m, C) float, rows summing to 1
    """
    m, V, _ = verts.shape
    nv = polygon_vertex_counts(verts)
    C = max(4, V)
    pts = np.zeros((m, C, 3))
    w = np.zeros((m, C))
    tri = nv == 3
    if tri.any():
        t = verts[tri][:, :3]
        pts[tri, :3] = np.einsum("qk,mkd->mqd", TRI3, t)
        pts[tri, 3:] = pts[tri, 2:3]
        w[tri, :3] = 1.0 / 3.0
    quad = nv == 4
    if quad.any():
        q = verts[quad][:, :4]
        u, v = np.meshgrid(GAUSS2, GAUSS2, indexing="ij")
        u, v = u.ravel(), v.ravel()
        b = np.stack([(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v], axis=1)  # (4, 4)
        p = np.einsum("qk,mkd->mqd", b, q)
        du = ((1 - v)[None, :, None] * (q[:, 1:2] - q[:, 0:1]) + v[None, :, None] * (q[:, 2:3] - q[:, 3:4]))
        dv = ((1 - u)[None, :, None] * (q[:, 3:4] - q[:, 0:1]) + u[None, :, None] * (q[:, 2:3] - q[:, 1:2]))
        jac = np.linalg.norm(np.cross(du, dv), axis=-1)  # (mq, 4)
        pts[quad, :4] = p
        pts[quad, 4:] = p[:, -1:]
        w[quad, :4] = jac / np.maximum(jac.sum(axis=1, keepdims=True), 1e-300)
    other = ~(tri | quad)
    if other.any():
        kids, _ = subdivide_midpoint(verts[other])  # (k, C, V, 3)
        k = kids.shape[0]
        flat = kids.reshape(k * C, V, 3)
        pts[other] = geo.polygon_centroids(flat).reshape(k, C, 3)
        a = np.linalg.norm(geo.polygon_area_vectors(flat), axis=-1).reshape(k, C)
        # padded children repeat the last one: count each distinct child once
        cnt = nv[other]
        a = np.where(np.arange(C)[None, :] < cnt[:, None], a, 0.0)
        w[other] = a / np.maximum(a.sum(1, keepdims=True), 1e-300)
    return pts, w


def element_form_factors(recv_verts, recv_normals, src_verts, n_points=None, quad=None):
    """Unoccluded element-to-element form factors ``F(i -> j)``.

    Parameters
    ----------
    recv_verts : (m, V, 3) float
        Padded receiver polygons ``i``.
    recv_normals : (m, 3) float
    src_verts : (m, W, 3) float
        Padded source polygons ``j``.
    n_points : int, optional
        Use an ``n x n`` stratified grid of receiver points instead of the
        subdivision quadrature (for convergence tests).
    quad : ((m, C, 3) float, (m, C) float), optional
        The receivers' :func:`quadrature`, when already known.

    Returns
    -------
    (m,) float
    """
    if quad is not None:
        pts, w = quad
    elif n_points is None:
        pts, w = quadrature(recv_verts)
    else:
        g = (np.arange(n_points) + 0.5) / n_points
        u = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(1, -1, 2).repeat(len(recv_verts), 0)
        pts = geo.sample_polygons(recv_verts, u)
        w = np.full(pts.shape[:2], 1.0 / pts.shape[1])
    m = len(pts)
    return pair_element_form_factors(pts, w, recv_normals, np.arange(m), src_verts, np.arange(m))


def subdivide_midpoint(verts):
    """Children of padded convex polygons under the midpoint rule.

    A triangle splits into four triangles at its edge midpoints; a polygon of
    ``k >= 4`` vertices into ``k`` quadrilaterals ``(v_i, m_i, c, m_i-1)``
    around its centroid ``c`` (four for a quadrilateral).

    Parameters
    ----------
    verts : (m, V, 3) float

    Returns
    -------
    children : (m, C, V, 3) float
        ``C = max(4, V)`` padded children per polygon; polygons with fewer
        children repeat their last child.
    counts : (m,) int
    """
    m, V, _ = verts.shape
    nv = polygon_vertex_counts(verts)
    C = max(4, V)
    out = np.empty((m, C, V, 3))
    counts = np.where(nv == 3, 4, nv)
    tri = nv == 3
    if tri.any():
        v = verts[tri]
        a, b, c = v[:, 0], v[:, 1], v[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        kids = np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                         np.stack([ab, bc, ca], 1)], 1)  # (t, 4, 3, 3)
        kids = np.concatenate([kids, kids[:, :, -1:, :].repeat(V - 3, 2)], axis=2)
        kids = np.concatenate([kids, kids[:, -1:].repeat(C - 4, 1)], axis=1)
        out[tri] = kids
    for k in np.unique(nv[~tri]):
        sel = nv == k
        v = verts[sel][:, :k]  # (t, k, 3)
        mids = (v + np.roll(v, -1, axis=1)) / 2  # m_i between v_i and v_i+1
        if k == 4:
            cen = mids.mean(axis=1)
        else:
            cen = geo.polygon_centroids(verts[sel])
        prev = np.roll(mids, 1, axis=1)
        q = np.stack([v, mids, np.broadcast_to(cen[:, None, :], v.shape), prev], axis=2)  # (t, k, 4, 3)
        q = np.concatenate([q, q[:, :, -1:, :].repeat(V - 4, 2)], axis=2) if V > 4 else q
        q = np.concatenate([q, q[:, -1:].repeat(C - k, 1)], axis=1) if C > k else q
        out[sel] = q
    return out, counts


def polygon_vertex_counts(verts):
    """Vertex counts of padded polygons (trailing repeats removed), ``(m, V, 3) -> (m,)``."""
    same = np.all(verts[:, 1:] == verts[:, :-1], axis=-1)  # (m, V-1)
    # count trailing repeats
    rev = same[:, ::-1]
    trailing = np.argmin(rev, axis=1)
    trailing = np.where(rev.all(axis=1), same.shape[1], trailing)
    return verts.shape[1] - trailing
