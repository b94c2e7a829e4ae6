"""The interpolation refinement: leaves subdivided where a quadratic interpolant of the
solution's point values (:class:`radiosity.solver.points.PointValues`) misses them.
"""

from __future__ import annotations

import numpy as np

from radiosity.solver.points import PointValues

#: relative errors of the interpolation refinement (:func:`interp_refine`) are taken against the
#: value plus this fraction of the scene's mean radiosity (near-black regions are not refined for
#: nothing)
INTERP_FLOOR = 0.05


def interp_refine(s):
    """Subdivide the leaves of solve state ``s`` (:class:`radiosity.solver.state.SolverState`) whose point values a
    quadratic interpolant misses.

    For each leaf (large enough to refine), the radiosity is evaluated at its corners, at the
    midpoints of its edges and of its fan's diagonals, and at the centroids of its fan
    triangles (:class:`PointValues`: exact direct light and the links of
    the leaf and its ancestors); the error of the P2 interpolant of each fan triangle at its
    centroid, relative to the value there plus a floor (:data:`INTERP_FLOOR` of the scene's
    mean radiosity), squared and weighted by the leaf's share of the scene's area, is compared
    with ``interp_eps``. Repeated until no leaf fails; the new leaves have no links of their
    own (their ancestors' links serve them).

    Returns
    -------
    int
        Leaves subdivided.
    """
    h, opt = s.h, s.opt
    a_min = opt.interp_a_eps * s.total_area
    total = 0
    lum = np.array([0.2126, 0.7152, 0.0722])
    area_s = np.array([srf.area for srf in s.scene.surfaces])
    recv = (s.E_s.max(axis=1) == 0)
    for _ in range(16):
        s.extend_B()
        leaves = h.leaves
        ok = h.refinable[leaves] & (h.area[leaves] > 4 * a_min)
        if h.n >= opt.max_elements:
            break
        cand = leaves[ok]
        if not len(cand):
            break
        B_surf = np.zeros(len(s.scene.surfaces))
        lb = s.B[leaves] @ lum
        np.add.at(B_surf, h.surface[leaves], lb * h.area[leaves])
        floor = INTERP_FLOOR * float(B_surf[recv].sum() / max(area_s[recv].sum(), 1e-300))
        if floor <= 0:  # no light on the receivers yet (a state before any solve): the whole scene's mean
            floor = INTERP_FLOOR * float(B_surf.sum() / max(area_s.sum(), 1e-300))
        # the estimate needs the shape of the values, which the exact direct part gives: the
        # links' part is taken as the links have it (no sources pushed down)
        pv = PointValues(s.scene, h, s.links, s.B, exposure=s.node_exposure(), clusters=s.clusters)
        err = np.zeros(len(cand))
        for k in np.unique(h.nverts[cand]):
            sel = np.nonzero(h.nverts[cand] == k)[0]
            ids = cand[sel]
            P = h.verts[ids, :k]  # (m, k, 3)
            m = len(ids)
            # nodes: corners, edge midpoints, diagonal midpoints (0, d), d = 2 .. k-2;
            # test points: the centroids of the fan triangles (0, t, t + 1)
            mids = 0.5 * (P + np.roll(P, -1, axis=1))
            diag = 0.5 * (P[:, :1] + P[:, 2:k - 1]) if k > 3 else np.zeros((m, 0, 3))
            cen = (P[:, :1] + P[:, 1:k - 1] + P[:, 2:k]) / 3.0
            pts = np.concatenate([P, mids, diag, cen], axis=1)  # (m, q, 3)
            q = pts.shape[1]
            toward = np.repeat(h.centroid[ids], q, axis=0)
            v = (pv.values(pts.reshape(-1, 3), np.repeat(ids, q), toward=toward) @ lum).reshape(m, q)
            vc, vm, vd = v[:, :k], v[:, k:2 * k], v[:, 2 * k:2 * k + max(k - 3, 0)]
            vt = v[:, 2 * k + max(k - 3, 0):]
            for t in range(1, k - 1):
                # fan triangle (0, t, t+1): its three edges' midpoints
                m0t = vm[:, 0] if t == 1 else vd[:, t - 2]
                mt = vm[:, t]
                mt0 = vm[:, k - 1] if t == k - 2 else vd[:, t - 1]
                p2 = (-(vc[:, 0] + vc[:, t] + vc[:, t + 1]) + 4.0 * (m0t + mt + mt0)) / 9.0
                e = np.abs(vt[:, t - 1] - p2) / (np.abs(vt[:, t - 1]) + floor)
                err[sel] = np.maximum(err[sel], e)
        bad = cand[(h.area[cand] / s.total_area) * err ** 2 > opt.interp_eps]
        if not len(bad):
            break
        h.subdivide(bad)
        total += len(bad)
    s.extend_B()
    return total
