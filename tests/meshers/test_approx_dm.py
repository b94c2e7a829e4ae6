"""The approximate discontinuity meshers: quality triangulation cures the report's slivers, shadow
contours are honoured."""

import math

import numpy as np
import pytest

from helpers import polygon_area_2d
from radiosity.geometry import polygons as geo
from radiosity.meshers import build_mesh
from radiosity.meshers.quality import element_angles
from radiosity.scene.format import load_scene
from radiosity.visibility.shadows import cluster_emitters, shadow, simplify

MIN_ANGLE = 25.0  # approx-dm-quality's default


def _leaf_triangle_min_angles(h):
    leaves = h.leaves
    tri = leaves[h.nverts[leaves] == 3]
    return tri, np.nanmin(element_angles(h, tri), axis=1)


def _constraint_segments(scene, r):
    """approx-dm's input constraints on surface ``r``, one ``(m, 2, 2)`` array per convex piece:
    the piece's outline and the default-simplified penumbra and umbra contours of every
    emitter cluster clipped to it (receiver 2D frame)."""
    import manifold3d

    s = scene.surfaces[r]
    shadows = [simplify(shadow(scene, r, list(cl)), surface=s) for cl in cluster_emitters(scene) if r not in cl]
    out = []
    for piece in s.convex_pieces():
        p2 = geo.to_2d(piece, s.frame)
        contours = [p2]
        for sh in shadows:
            q = sh.rf.to_unit(p2)
            if polygon_area_2d(q) < 0:
                q = q[::-1]
            pcs = manifold3d.CrossSection([q], manifold3d.FillRule.Positive)
            for w in ("penumbra", "umbra"):
                contours += [sh.rf.from_unit(np.asarray(c)) for c in (getattr(sh, w) ^ pcs).to_polygons()]
        out.append(np.concatenate([np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in contours]))
    return out


def _meeting_angle(s1, s2, eps):
    """Smallest angle (degrees) at which two segments meet (shared endpoint, T-junction or
    crossing, within ``eps``); None when they do not meet or are collinear and overlapping."""
    a0, a1 = s1
    b0, b1 = s2
    da, db = a1 - a0, b1 - b0
    la, lb = np.linalg.norm(da), np.linalg.norm(db)
    if la <= eps or lb <= eps:
        return None
    if max(abs((p - a0)[0] * da[1] - (p - a0)[1] * da[0]) / la for p in (b0, b1)) < eps:
        return None  # collinear
    best = None
    for p, po in ((a0, a1), (a1, a0)):
        for q, qo in ((b0, b1), (b1, b0)):
            if np.linalg.norm(p - q) < eps:
                u, v = po - p, qo - q
                ang = math.degrees(math.acos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1, 1)))
                best = ang if best is None else min(best, ang)
    if best is not None:
        return best
    den = da[0] * db[1] - da[1] * db[0]
    if abs(den) < 1e-300:
        return None  # parallel, apart
    w = b0 - a0
    t = (w[0] * db[1] - w[1] * db[0]) / den
    u = (w[0] * da[1] - w[1] * da[0]) / den
    if -eps / la <= t <= 1 + eps / la and -eps / lb <= u <= 1 + eps / lb:
        return math.degrees(math.asin(min(1.0, abs(den) / (la * lb))))
    return None


def _on_segments(p, segs, eps):
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    t = np.clip(((p - a) * d).sum(1) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
    return set(np.nonzero(np.linalg.norm(a + t[:, None] * d - p, axis=1) < eps)[0].tolist())


def _excused(scene, h, bad_ids, limit):
    """Which of the skinny triangles ``bad_ids`` Triangle may leave: those whose shortest edge
    joins two input constraint segments that meet at less than ``limit`` degrees (a small input
    angle, which quality refinement cannot remove). Points are "on" a segment within 4x
    approx-dm's snapping distance (1e-5 of the surface size)."""
    out = np.zeros(len(bad_ids), dtype=bool)
    cache = {}
    for n, i in enumerate(bad_ids):
        r = int(h.surface[i])
        s = scene.surfaces[r]
        eps = 1e-5 * geo.diameter(s.outer_2d())
        if r not in cache:
            info = []
            for segs in _constraint_segments(scene, r):
                pairs = set()
                for a in range(len(segs)):
                    for b in range(a + 1, len(segs)):
                        ang = _meeting_angle(segs[a], segs[b], eps)
                        if ang is not None and ang < limit:
                            pairs.add((a, b))
                info.append((segs, pairs))
            cache[r] = info
        t2 = geo.to_2d(h.verts[i, :3], s.frame)
        k = int(np.argmin([np.linalg.norm(t2[(j + 1) % 3] - t2[j]) for j in range(3)]))
        p, q = t2[k], t2[(k + 1) % 3]
        for segs, pairs in cache[r]:
            sp, sq = _on_segments(p, segs, 4 * eps), _on_segments(q, segs, 4 * eps)
            if any((min(x, y), max(x, y)) in pairs for x in sp for y in sq if x != y):
                out[n] = True
                break
    return out


def test_approx_dm_quality_triangle_occluder(scene):
    """approx-dm-quality (min_angle 25) on triangle-occluder: every leaf is a triangle, none
    with an angle below 24.5 degrees (measured: 62 triangles, smallest angle 25.28 degrees)."""
    s = scene("triangle-occluder")
    h = build_mesh(s, "approx-dm-quality").hierarchy
    tri, amin = _leaf_triangle_min_angles(h)
    print(f"\napprox-dm-quality on triangle-occluder: {len(tri)} triangles, min angle {amin.min():.3f}")
    assert len(tri) == len(h.leaves)
    assert amin.min() >= MIN_ANGLE - 0.5


def test_approx_dm_quality_vega_room(scene):
    """approx-dm-quality on vega-room: Triangle's quality refinement, its Steiner points capped per
    piece (radiosity.meshers.cdt.STEINER_PER_VERTEX), leaves faces with no shadow on them a
    handful of triangles, and on the union's contours alone (``occluder_lines="union"``, the
    report's) it improves the shapes.

    Measured: default 3,225 triangles, the table legs' faces 10 to 68 each (15 or fewer on 15 of
    the 16; leg2's back carries the mullions' and legs' shadow lines); with the union's contours
    976 triangles, median radius ratio 0.533 (approx-dm: 0.296). With every occluder's vertex
    lines the lines run close and nearly parallel (the mullions' shadows), their triangles are
    long along them, and the quality refinement no longer raises the median radius ratio (0.316
    against approx-dm's 0.324): those triangles follow the shadow, which varies across them.
    Without the cap the unsimplified shadow contours (their sharp input angles) drive the
    refinement to 128,219 triangles.
    """
    s = scene("vega-room")
    quality = build_mesh(s, "approx-dm-quality")
    h = quality.hierarchy
    tri, amin = _leaf_triangle_min_angles(h)
    assert len(tri) == len(h.leaves)
    per_surface = np.bincount(h.surface[h.leaves], minlength=len(s.surfaces))
    legs = {x.name: int(per_surface[k]) for k, x in enumerate(s.surfaces) if x.name.startswith("leg")}
    print(f"\napprox-dm-quality on vega-room: {len(tri)} triangles, median radius ratio "
          f"{quality.stats.quality['median_radius_ratio']:.3f}; legs {legs}")
    assert len(legs) == 16 and max(legs.values()) <= 100, legs
    assert sum(v <= 16 for v in legs.values()) >= 12, legs
    assert len(tri) < 5000
    plain, union = (build_mesh(s, m, occluder_lines="union") for m in ("approx-dm", "approx-dm-quality"))
    assert len(union.hierarchy.leaves) < 2000
    assert union.stats.quality["median_radius_ratio"] >= 1.5 * plain.stats.quality["median_radius_ratio"]


def test_approx_dm_slivers_triangle_occluder(scene):
    """approx-dm without quality refinement leaves slivers on triangle-occluder (the report's
    sliver problem). Measured: 36 triangles, 11 with an angle under 20 degrees, 4 under 10,
    smallest 7.54 degrees; asserted: at least 5 under 20 degrees and the smallest under 10."""
    s = scene("triangle-occluder")
    res = build_mesh(s, "approx-dm")
    tri, amin = _leaf_triangle_min_angles(res.hierarchy)
    n20 = int((amin < 20).sum())
    print(f"\napprox-dm on triangle-occluder: {len(tri)} triangles, {n20} under 20 deg, "
          f"{int((amin < 10).sum())} under 10 deg, min angle {amin.min():.3f}")
    assert n20 >= 5
    assert amin.min() < 10
    assert res.stats.quality["slivers"]["min_angle_lt_20"]["count"] == n20


@pytest.mark.parametrize("scene_name", ["triangle-occluder", "triangle-occluder-rotated"])
def test_quality_triangulation_cures_the_slivers(scene_name):
    """approx-dm-quality (minimum angle 25) on the triangle occluders: no triangle under 24.5
    degrees anywhere, so none has to be counted apart as lying where two input constraints
    meet at a smaller angle (those are counted on the Vega room in
    ``test_shadows.test_approx_dm_quality_vega_room``). Measured: 62 triangles, smallest 25.28
    degrees (rotated: 74, 26.10). Plain approx-dm on the same constraints: 36 triangles, 11
    (rotated 10) under 20 degrees."""
    scene = load_scene(scene_name)
    q = build_mesh(scene, "approx-dm-quality").stats.quality
    assert q["min_angle"] > 25.0 - 0.5
    assert q["slivers"]["min_angle_lt_20"]["count"] == 0
    plain = build_mesh(scene, "approx-dm").stats.quality
    assert plain["slivers"]["min_angle_lt_20"]["count"] >= 5
