"""The visible change a discontinuity line makes, and the lines worth meshing.

A critical segment (:func:`radiosity.visibility.discontinuities.critical_segments`) marks where the direct
light of one emitter changes form: its derivative jumps across a degree-1 line, its second
derivative across a degree-2 line. Whether the mesh gains by following the line depends on how
much light changes there. Most lines of a real scene change nothing one can see: the wedges of a
finely tessellated occluder (a sphere of 5,120 triangles casts 2,000 lines, each a kink of a
fraction of a degree in the penumbra's profile) or of an occluder far from a bright emitter.
Hedley, Worrall and Paddon (1997) cull such lines by sampling the illumination on either side of
each one; about half of the lines of their scenes made no perceptible change. This module does
the same with the exact direct light (:func:`radiosity.visibility.backprojection.direct_irradiance`):

* Across each segment, at :data:`ALONG` of its length, the direct irradiance of its emitter is
  evaluated at five points ``x + j h n`` (``j = -2 .. 2``, ``n`` the receiver-plane normal of the
  segment). The third difference of four consecutive samples on either side,
  ``E(2h) - 3 E(h) + 3 E(0) - E(-h)``, is what a quadratic element spanning the line misses at its
  far node: ``J h`` for a jump ``J`` in the derivative, ``K h^2 / 2`` for a jump ``K`` in the
  second derivative, and ``E''' h^3`` (small) where the light is smooth.
* The change is wanted at ``H``, a quarter of the penumbra's width there (the emitter's diameter
  times the ratio of the occluder feature's distance to the receiver point over its distance to the
  emitter feature, along the line of sight through it: similar triangles), kept between
  :data:`H_MIN` and :data:`H_MAX` of the receiver's size. The samples are ``h`` apart, ``H`` or
  half the distance to the nearest other line of the same emitter if that is less (so that they
  measure this line's change, not its neighbour's; at least ``H / 8``), and the change they
  measure is scaled to ``H`` as the line's degree says: by ``H / h`` for a jump in the
  derivative, ``(H / h)^2`` in the second derivative.
* The change is relative to the brightness at the line: the direct irradiance of every emitter
  there, plus the scene's ambient irradiance (Cohen et al. 1988: the emitted power times ``rho /
  (1 - rho)`` over the total area, ``rho`` the area-weighted reflectance), which stands in for the
  indirect light that lifts the umbrae.

A segment whose largest relative change stays below the threshold is culled; contact lines (D0)
are always kept, as is a segment whose samples all leave its receiver. At most :data:`EVAL_LINES`
segments of each emitter are sampled, in order of :func:`priority`, and none of an occluder feature
flatter than :data:`SHARP_MIN`; the others are culled unsampled and counted.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.visibility.backprojection import direct_irradiance

#: fractions of a segment's length where it is sampled across (its middle only when it is shorter
#: than LONG times its receiver's diameter)
ALONG = (0.25, 0.5, 0.75)
LONG = 1.0 / 8
#: at most this many segments of each emitter are sampled (those of the highest priority); the rest
#: are culled unsampled (a dense fan of lines of a tessellated occluder, each changing the light by
#: next to nothing, would otherwise cost minutes of exact direct light)
EVAL_LINES = 1024
#: segments of features flatter than this (:func:`radiosity.visibility.discontinuities.feature_sharpness`: faces
#: within about 11 degrees of flat, as on a tessellated curved surface) are culled unsampled: they
#: change the light by about this fraction of what a right-angled edge does
SHARP_MIN = 0.01
#: the step across a segment is kept in [H_MIN, H_MAX] times its receiver's diameter
H_MIN, H_MAX = 1e-4, 1.0 / 16
#: luminance weights of linear RGB (Rec. 709)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def ambient_irradiance(scene):
    """The scene's ambient irradiance, the indirect light's rough level (radiosity units):
    ``sum_e pi L_e A_e rho / ((1 - rho) A)`` with ``rho`` the area-weighted luminance reflectance
    of the surfaces (Cohen, Chen, Wallace and Greenberg 1988), as luminance."""
    area = np.array([s.area for s in scene.surfaces])
    refl = np.array([scene.material_of(s).reflectance @ LUMINANCE for s in scene.surfaces])
    rho = float(np.clip((refl * area).sum() / max(area.sum(), 1e-300), 0.0, 0.99))
    flux = sum(np.pi * (scene.material_of(scene.surfaces[e]).radiance @ LUMINANCE) * scene.surfaces[e].area
               for e in scene.emitters)
    return float(flux * rho / ((1 - rho) * max(area.sum(), 1e-300)))


def _occluder_ratio(segs, x, emitter_height):
    """Height of the occluder feature above the receiver over the emitter side's height above the
    feature, at points ``x`` ``(n, 3)`` of the segments ``segs`` (one point each), ``-> (n,)``."""
    a, b = segs.occluder[:, 0], segs.occluder[:, 1]
    apex = segs.apex
    # the point of the occluder feature on the line of sight: the EV vertex, or for VE the point
    # of the edge nearest to the line from the emitter vertex through x
    d1 = x - apex
    d2 = b - a
    r = apex - a
    a11, a12, a22 = (d1 * d1).sum(1), (d1 * d2).sum(1), (d2 * d2).sum(1)
    b1, b2 = (d1 * r).sum(1), (d2 * r).sum(1)
    den = a11 * a22 - a12 * a12
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-300 * np.maximum(a11 * a22, 1e-300), (a11 * b2 - a12 * b1) / den, 0.0)
    s = np.clip(np.nan_to_num(s), 0.0, 1.0)
    p = np.where((segs.kind == "EV")[:, None], a, a + s[:, None] * d2)
    hp = np.linalg.norm(p - x, axis=1)  # along the line of sight: the similar triangles' ratio
    he = np.where(segs.kind == "VE", np.linalg.norm(apex - p, axis=1), emitter_height)
    return hp / np.maximum(he, 1e-300)


def segment_significance(scene, segs, budget=None):
    """The relative visible change of each segment (see the module docstring), ``-> (n,) float``;
    ``inf`` for contact lines and segments that could not be sampled, NaN for those left
    unevaluated by the ``budget`` (default :data:`EVAL_LINES`): at most that many segments of each
    emitter are sampled, those of the highest :func:`priority` first."""
    budget = EVAL_LINES if budget is None else int(budget)
    n = len(segs)
    out = np.full(n, np.inf)
    todo = np.nonzero(segs.degree > 0)[0]
    if not len(todo):
        return out
    sub = segs.select(todo)
    normals = np.array([s.normal for s in scene.surfaces])
    diam = np.array([geo.diameter(s.outer) for s in scene.surfaces])
    nr = normals[sub.receiver]
    d = sub.b - sub.a
    across = np.cross(nr, d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None])
    across /= np.maximum(np.linalg.norm(across, axis=1), 1e-300)[:, None]
    amb = ambient_irradiance(scene)
    J = np.arange(-2, 3)
    best = np.zeros(len(sub))
    sampled = np.zeros(len(sub), bool)
    evaluated = np.zeros(len(sub), bool)
    for e in np.unique(sub.emitter):
        m = np.nonzero(sub.emitter == e)[0]
        scale = _scales(scene, sub, m, e, (sub.a[m] + sub.b[m]) / 2, np.arange(len(m)))
        pr = priority(sub.sharpness[m], scale["gap"], scale["width"])
        m = m[np.argsort(-pr, kind="stable")[:budget]]
        m = m[sub.sharpness[m] >= SHARP_MIN]
        if not len(m):
            continue
        evaluated[m] = True
        # sample points along each segment: its middle, or three for a long one
        long_ = np.linalg.norm(d[m], axis=1) > LONG * diam[sub.receiver[m]]
        t = [np.array([0.5]) if lg else np.asarray(ALONG) for lg in long_]
        rep = np.repeat(np.arange(len(m)), [len(x) for x in t])
        tt = np.concatenate(t)
        xf = sub.a[m[rep]] + tt[:, None] * d[m[rep]]
        sc = _scales(scene, sub, m, e, xf, rep)
        lo, hi = H_MIN * diam[sub.receiver[m[rep]]], H_MAX * diam[sub.receiver[m[rep]]]
        H = np.clip(0.25 * sc["width"], lo, hi)
        h = np.clip(np.maximum(np.minimum(H, 0.5 * sc["gap"]), H / MAX_SHRINK), lo, hi)
        pts = xf[:, None, :] + (J[None, :, None] * h[:, None, None]) * across[m[rep]][:, None, :]  # (k, 5, 3)
        recv = np.repeat(sub.receiver[m[rep]], len(J))
        nrm = np.repeat(nr[m[rep]], len(J), axis=0)
        inside = _on_receivers(scene, pts.reshape(-1, 3), recv).reshape(-1, len(J))
        E = np.zeros((len(xf), len(J)))
        if inside.any():
            ev = direct_irradiance(scene, pts.reshape(-1, 3)[inside.ravel()], nrm[inside.ravel()],
                                   recv[inside.ravel()], emitters=[int(e)]) @ LUMINANCE
            E.ravel()[np.nonzero(inside.ravel())[0]] = ev
        # brightness at the line: every emitter's direct light plus the ambient level
        if len(scene.emitters) == 1:
            total = E[:, 2] + amb
        else:
            total = direct_irradiance(scene, xf, nr[m[rep]], sub.receiver[m[rep]]) @ LUMINANCE + amb
        fwd = np.abs(E[:, 4] - 3 * E[:, 3] + 3 * E[:, 2] - E[:, 1])
        bwd = np.abs(E[:, 0] - 3 * E[:, 1] + 3 * E[:, 2] - E[:, 3])
        ok_f, ok_b = inside[:, 1:].all(axis=1), inside[:, :4].all(axis=1)
        rel = np.maximum(np.where(ok_f, fwd, 0.0), np.where(ok_b, bwd, 0.0)) / np.maximum(total, 1e-300)
        rel *= (H / h) ** sub.degree[m[rep]]  # the change at the penumbra's scale (J h, K h^2 / 2 grow so)
        ok = ok_f | ok_b
        np.maximum.at(best, m[rep], np.where(ok, rel, 0.0))
        np.logical_or.at(sampled, m[rep], ok)
    out[todo] = np.where(evaluated, np.where(sampled, best, np.inf), np.nan)
    return out


def priority(sharpness, gap, width):
    """The order in which segments are sampled: the occluder feature's sharpness
    (:func:`radiosity.visibility.discontinuities.feature_sharpness`) times the distance to the nearest other
    line over the penumbra's width (at most 1). A line of a dense fan of a tessellated occluder
    changes the light by about this fraction of what an isolated sharp one does."""
    return sharpness * np.minimum(1.0, gap / np.maximum(width, 1e-300))


def _scales(scene, sub, m, e, x, rep):
    """The penumbra's width and the distance to the nearest other line of emitter ``e`` at points
    ``x`` ``(k, 3)`` of the segments ``m[rep]``: ``{"width": (k,), "gap": (k,)}``."""
    s_rep = sub.select(m[rep])
    nr = np.array([scene.surfaces[r].normal for r in s_rep.receiver])
    centre = np.mean(scene.surfaces[e].outer, axis=0)
    ratio = _occluder_ratio(s_rep, x, np.abs(((centre - s_rep.occluder[:, 0]) * nr).sum(1)))
    return {"width": geo.diameter(scene.surfaces[e].outer) * ratio, "gap": _nearest_other(sub, m, x, rep)}


#: points per segment of the nearest-line search
GAP_SAMPLES = 9
#: points within this fraction of a segment's length of its line lie on it (the nearest-line search)
COLLINEAR = 1e-6
#: the samples across a segment are at least H / MAX_SHRINK apart (closer, the change of a
#: second-degree line is below what the exact direct light resolves)
MAX_SHRINK = 8


def _nearest_other(sub, m, x, rep):
    """Distance from each point ``x`` ``(k, 3)`` (on segment ``m[rep]``) to the nearest other segment
    among ``m`` on the same receiver (sampled at :data:`GAP_SAMPLES` points each), ``-> (k,)``.
    Points of the other segments on this segment's own line (a collinear copy: the wedges of two
    features often project onto one line) do not count."""
    from scipy.spatial import cKDTree

    out = np.full(len(x), np.inf)
    u = np.linspace(0.0, 1.0, GAP_SAMPLES)
    for r in np.unique(sub.receiver[m]):
        mine = m[sub.receiver[m] == r]
        if len(mine) < 2:
            continue
        pts = (sub.a[mine, None, :] + u[None, :, None] * (sub.b[mine] - sub.a[mine])[:, None, :]).reshape(-1, 3)
        owner = np.repeat(mine, GAP_SAMPLES)
        tree = cKDTree(pts)
        q = np.nonzero(sub.receiver[m[rep]] == r)[0]
        k = min(len(pts), 2 * GAP_SAMPLES + 2)
        dist, idx = tree.query(x[q], k=k)
        seg = m[rep][q]
        d = sub.b[seg] - sub.a[seg]
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        rel = pts[idx] - sub.a[seg][:, None, :]
        off = np.linalg.norm(rel - (rel @ d[:, :, None]) * d[:, None, :], axis=2)  # distance to the line
        scale = np.linalg.norm(sub.b[seg] - sub.a[seg], axis=1)[:, None]
        other = (owner[idx] != seg[:, None]) & (off > COLLINEAR * scale)
        dist = np.where(other, dist, np.inf).min(axis=1)
        out[q] = dist
    return out


def _on_receivers(scene, points, receivers):
    """Whether each point ``(n, 3)`` (in its receiver's plane) lies on its receiver, ``-> (n,) bool``."""
    inside = np.zeros(len(points), bool)
    for r in np.unique(receivers):
        m = receivers == r
        s = scene.surfaces[r]
        p2 = geo.to_2d(points[m], s.frame)
        ins = geo.points_in_contour(p2, s.outer_2d())
        for hole in s.holes_2d():
            ins &= ~geo.points_in_contour(p2, hole)
        inside[m] = ins
    return inside


def cull_segments(scene, segs, threshold):
    """The segments whose visible change reaches ``threshold`` (contact lines always), counts, and
    the segments culled.

    Returns
    -------
    Segments
    dict
        ``threshold``, ``culled`` and ``kept`` per degree (``D1``, ``D2``), ``unsampled`` (culled
        past the sampling budget), ``culled_length_fraction``.
    Segments
        The culled ones.
    """
    stats = {"threshold": float(threshold)}
    if threshold <= 0 or not len(segs):
        keep = np.ones(len(segs), bool)
        unsampled = np.zeros(len(segs), bool)
    else:
        sig = segment_significance(scene, segs)
        unsampled = np.isnan(sig)
        keep = ~unsampled & (sig >= threshold)
    ln = segs.length()
    for deg in (1, 2):
        m = segs.degree == deg
        stats[f"D{deg}"] = {"kept": int((keep & m).sum()), "culled": int((~keep & m).sum())}
    stats["unsampled"] = int(unsampled.sum())
    tot = float(ln[segs.degree > 0].sum())
    stats["culled_length_fraction"] = float(ln[~keep].sum() / tot) if tot > 0 else 0.0
    return segs.select(keep), stats, segs.select(~keep)
