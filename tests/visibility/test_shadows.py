"""Shadow polygons (radiosity.visibility.shadows).

* the exact umbra and penumbra of the triangle-occluder scene, derived by hand;
* invariants: umbra inside penumbra inside receiver;
* property-based checks of ``shadow()`` against segment-triangle ray casting, degenerate
  configurations included;
* the general penumbra of an occluder at the emitter's heights; the exact umbra of an occluder
  with a hole;
* emitter clustering.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import dist_to_segments, inside_even_odd, polygon_area_2d
from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.scene.format import parse_scene
from radiosity.visibility.shadows import (
    ReceiverFrame,
    cluster_emitters,
    convex_shadow,
    penumbra_general,
    receiver_region,
    shadow,
)

# ----------------------------------------------------------------------------
# Small geometric helpers (all in numpy, independent of the library's own)
# ----------------------------------------------------------------------------


def _contour_edges(contours):
    if not contours:
        return np.zeros((0, 2)), np.zeros((0, 2))
    a = np.concatenate([c for c in contours])
    b = np.concatenate([np.roll(c, -1, axis=0) for c in contours])
    return a, b


def _segment_hits(x, l, tris, t_lo, t_hi):
    """Möller-Trumbore: does the segment ``x + t (l - x)``, ``t_lo < t < t_hi``, cross a triangle?

    Parameters
    ----------
    x : (n, 3) receiver points
    l : (m, 3) emitter points
    tris : (k, 3, 3)
    t_lo, t_hi : float or (n, m) float

    Returns
    -------
    (n, m) bool
    """
    d = l[None, :, None, :] - x[:, None, None, :]  # (n, m, 1, 3)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(d, e2[None, None])  # (n, m, k, 3)
    det = (p * e1[None, None]).sum(-1)
    ok = np.abs(det) > 1e-300
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = x[:, None, None, :] - v0[None, None]
    u = (s * p).sum(-1) * inv
    q = np.cross(s, e1[None, None])
    v = (d * q).sum(-1) * inv
    t = (q * e2[None, None]).sum(-1) * inv
    t_lo = np.asarray(t_lo, dtype=float)
    t_hi = np.asarray(t_hi, dtype=float)
    if t_lo.ndim:
        t_lo = t_lo[..., None]
    if t_hi.ndim:
        t_hi = t_hi[..., None]
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > t_lo) & (t < t_hi)
    return hit.any(axis=-1)


# ----------------------------------------------------------------------------
# 1. The triangle-occluder scene, by hand
# ----------------------------------------------------------------------------

PENUMBRA_XZ = np.array([[73.0, 86.0], [503.0, 86.0], [503.0, 191.0], [203.0, 491.0], [73.0, 491.0]])
PENUMBRA_AREA = 430.0 * 405.0 - 300.0 ** 2 / 2  # 129150
UMBRA_XZ = np.array([[203.0, 191.0], [268.0, 191.0], [203.0, 256.0]])
UMBRA_AREA = 65.0 ** 2 / 2  # 2112.5


def _check_polygon_3d(contours, expected_xz, y, atol):
    """One contour; every expected vertex within ``atol`` of a computed one; every computed
    vertex (collinear extras allowed) within ``atol`` of the expected polygon's boundary and
    within ``atol`` of the plane ``y``."""
    assert len(contours) == 1, f"expected one contour, got {len(contours)}"
    c = np.asarray(contours[0])
    assert np.all(np.abs(c[:, 1] - y) <= atol), c
    got = c[:, [0, 2]]
    dist_exp = np.linalg.norm(expected_xz[:, None] - got[None], axis=-1).min(axis=1)
    assert dist_exp.max() <= atol, (dist_exp, got)
    a, b = _contour_edges([expected_xz])
    dist_got = dist_to_segments(got, a, b)
    assert dist_got.max() <= atol, (dist_got, got)
    return got


def test_triangle_occluder_floor_shadow_exact(scene):
    """Penumbra and umbra of the triangle occluder on the floor, from the light.

    Light ``L``: ``x in [213, 343]``, ``z in [227, 332]``, ``y = 548.3``. Occluder ``T`` at
    ``y = 274.15`` (exactly half the light's height): right angle at ``(208, 209)`` (x, z),
    vertices ``(208, 209)``, ``(208, 359)``, ``(358, 209)``. Its shadow on the floor ``y = 0``
    from a light point ``l`` is ``l + (p - l) * 548.3 / (548.3 - 274.15) = 2 p - l`` (x, z), so
    from ``l`` the triangle ``2T - l = {x >= 416 - lx, z >= 418 - lz, x + z <= 1134 - lx - lz}``.

    Penumbra: the union over ``l`` of ``2T - l`` is the Minkowski sum ``2T + (-L)``, ``2T`` with
    vertices ``(416, 418), (416, 718), (716, 418)``, ``-L = [-343, -213] x [-332, -227]``.
    Walking the edges in angular order, +x (300 + 130), +z (105), the hypotenuse (-300, +300),
    -x (130), -z (300 + 105), from ``(416 - 343, 418 - 332)``: the pentagon
    ``(73, 86), (503, 86), (503, 191), (203, 491), (73, 491)``, the 430 x 405 rectangle less its
    corner triangle of legs 300: area ``174150 - 45000 = 129150`` mm^2.

    Umbra: the intersection over ``l``: ``x >= 416 - 213 = 203``, ``z >= 418 - 227 = 191``,
    ``x + z <= 1134 - 343 - 332 = 459``, the right triangle ``(203, 191), (268, 191), (203, 256)``
    with legs 65, area ``2112.5`` mm^2.

    Both lie inside the floor (x in [0, 549.6], z in [0, 559.2]). Checked in 3D within 1e-3 mm
    (collinear extra vertices allowed: the union of the two back-to-back occluder polygons'
    penumbras carries one at (73, 191)), areas within 1e-6 relative.
    """
    s = scene("triangle-occluder")
    floor = s.surface_index("floor")
    assert [s.surfaces[k].name for k in s.emitters] == ["light"]
    sh = shadow(s, floor, s.emitters)
    pen = _check_polygon_3d(sh.contours("penumbra", "3d"), PENUMBRA_XZ, 0.0, 1e-3)
    umb = _check_polygon_3d(sh.contours("umbra", "3d"), UMBRA_XZ, 0.0, 1e-3)
    assert sh.area("penumbra") == pytest.approx(PENUMBRA_AREA, rel=1e-6)
    assert sh.area("umbra") == pytest.approx(UMBRA_AREA, rel=1e-6)
    # the contours' own areas agree (counter-clockwise about the floor's normal +y means
    # clockwise in (x, z): negative shoelace area there)
    assert abs(polygon_area_2d(pen)) == pytest.approx(PENUMBRA_AREA, rel=1e-6)
    assert abs(polygon_area_2d(umb)) == pytest.approx(UMBRA_AREA, rel=1e-6)
    print(f"\npenumbra area {sh.area('penumbra')!r}, umbra area {sh.area('umbra')!r}")


def test_triangle_occluder_no_shadow_on_walls_and_ceiling(scene):
    """The light casts no shadow of anything on the back wall, the ceiling or the side walls.

    Back wall (``z = 559.2``): a ray from a light point ``l`` through an occluder point ``p``
    (``y = 274.15``, needs ``pz > lz``) reaches the wall at parameter
    ``t = (559.2 - lz) / (pz - lz) >= (559.2 - 227) / (359 - 227) = 2.52`` (``t = 1`` at ``p``,
    ``t = 2`` at the floor), so below the floor: off the wall. Side walls the same way:
    green (``x = 0``): ``t = lx / (lx - px) >= 343 / 135 = 2.54``; red (``x >= 552.8``):
    ``t >= (552.8 - 213) / (358 - 213) = 2.34``. The floor and the other walls, seen from the
    light, project off each wall too (they meet it only along its edges).
    Ceiling: the light hangs 0.5 mm below it facing down; an occluder would have to lie both
    between them (``548.3 < y < 548.8``) and in front of the light (``y < 548.3``).
    """
    s = scene("triangle-occluder")
    for name in ("back_wall", "ceiling", "green_wall", "red_wall"):
        sh = shadow(s, s.surface_index(name), s.emitters)
        assert sh.area("penumbra") == 0.0, name
        assert sh.area("umbra") == 0.0, name
        assert sh.contours("penumbra") == [] and sh.contours("umbra") == [], name


# ----------------------------------------------------------------------------
# 2. Invariants
# ----------------------------------------------------------------------------

SHADOW_REL = 1e-9  # area of umbra minus penumbra, of penumbra minus receiver, relative


@pytest.mark.parametrize("scene_name", ["triangle-occluder", "vega-room"])
def test_shadow_containment_on_scenes(scene, scene_name):
    """For every receiver and every emitter and emitter cluster: area(umbra - penumbra) and
    area(penumbra - receiver) are 0 within 1e-9 of the penumbra's / receiver's area
    (measured: exactly 0 on both scenes)."""
    s = scene(scene_name)
    groups = [[e] for e in s.emitters] + [list(c) for c in cluster_emitters(s)]
    checked = 0
    for r, surf in enumerate(s.surfaces):
        for ems in groups:
            if r in ems:
                continue
            sh = shadow(s, r, ems)
            region = receiver_region(surf, sh.rf)
            assert (sh.umbra - sh.penumbra).area() <= SHADOW_REL * max(sh.penumbra.area(), 1e-300), surf.name
            assert (sh.penumbra - region).area() <= SHADOW_REL * region.area(), surf.name
            assert sh.umbra.area() <= sh.penumbra.area() * (1 + SHADOW_REL) <= region.area() * (1 + 2 * SHADOW_REL)
            checked += 1
    assert checked > 0


# ----------------------------------------------------------------------------
# 3. The report's splitting counts
# ----------------------------------------------------------------------------


# ----------------------------------------------------------------------------
# 4. Triangle quality
# ----------------------------------------------------------------------------


# ----------------------------------------------------------------------------
# 5. Property-based checks of shadow() against ray casting
# ----------------------------------------------------------------------------

CAMERA = dict(origin=[0.0, 6.0, -12.0], target=[0.0, 0.0, 0.0], up=[0.0, 1.0, 0.0], fov=60.0, resolution=[16, 16])
MATERIALS = {"white": dict(reflectance=[0.7, 0.7, 0.7]),
             "lamp": dict(reflectance=[0.5, 0.5, 0.5], radiance=[1.0, 1.0, 1.0])}
MODES = ["generic", "touching", "edge-on", "coplanar", "cross-receiver", "cross-emitter"]
N_RECEIVER_POINTS = 400
BAND = 1e-6  # points closer than this fraction of the receiver's size to a contour are skipped
#: Containment slack in the receiver's unit frame (areas / the receiver's larger side squared):
#: manifold3d snaps to a ~2e-9 grid, so a Boolean result may poke out of its operand by a band
#: that thin along a contour of length <= 5 (measured: 2.3e-10, a sliver of the umbra outside
#: the penumbra along a shared edge, 2.8e-9 of the penumbra's area).
SHADOW_GRID_AREA = 1e-8


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _facing(verts, ny_sign):
    """Order a polygon so that its normal's y has the given sign."""
    verts = np.asarray(verts, dtype=float)
    return verts if geo.area_vector(verts)[1] * ny_sign > 0 else verts[::-1].copy()


def _rotate(v, axis, angle):
    axis = _unit(axis)
    return (v * math.cos(angle) + np.cross(axis, v) * math.sin(angle)
            + axis * (axis @ v) * (1 - math.cos(angle)))


def _configuration(seed, mode, nverts, tilted):
    """Receiver rectangle in ``y = 0`` (normal +y), emitter rectangle facing down, occluder
    triangle or convex quad (on a random ellipse) placed according to ``mode``.

    ``tilted``: the emitter is tilted by 5 to 45 degrees and the occluder kept below 0.9 of the
    emitter's lowest vertex (where the penumbra is the hull of the vertex projections), or with
    ``tilted="reach"`` below a height drawn between the emitter's lowest and highest vertex
    (where it is not, see :func:`test_tilted_emitter_occluder_at_emitter_height`); otherwise the
    emitter is parallel to the receiver at height H and the occluder may reach above it
    (``cross-emitter``).
    """
    rng = np.random.default_rng(seed)
    # receiver
    ra, rb = rng.uniform(0.5, 2.0, size=2)
    phi = rng.uniform(0, 2 * math.pi)
    ru = np.array([math.cos(phi), 0.0, math.sin(phi)])
    rv = np.array([-math.sin(phi), 0.0, math.cos(phi)])
    recv = np.array([sa * ra * ru + sb * rb * rv for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    recv[:, 1] = 0.0
    # emitter
    H = rng.uniform(1.0, 3.0)
    ec = np.array([rng.uniform(-1, 1), H, rng.uniform(-1, 1)])
    ep, eq = rng.uniform(0.05, 0.5, size=2)
    psi = rng.uniform(0, 2 * math.pi)
    eu = np.array([math.cos(psi), 0.0, math.sin(psi)])
    ev = np.array([-math.sin(psi), 0.0, math.cos(psi)])
    if tilted:
        beta = rng.uniform(0, 2 * math.pi)
        axis = np.array([math.cos(beta), 0.0, math.sin(beta)])
        tau = math.radians(rng.uniform(5, 45))
        eu, ev = _rotate(eu, axis, tau), _rotate(ev, axis, tau)
    emit = np.array([ec + sa * ep * eu + sb * eq * ev for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    if not tilted:
        emit[:, 1] = H
    emit = _facing(emit, -1)
    h_top = 0.9 * emit[:, 1].min() if tilted else H  # the occluder stays below, except cross-emitter
    if tilted == "reach":
        h_top = 1.05 * emit[:, 1].max()
    # occluder: a triangle or a convex quad inscribed in an ellipse of its plane
    gaps = rng.uniform(0.6, 1.4, size=nverts)
    theta = rng.uniform(0, 2 * math.pi) + 2 * math.pi * np.cumsum(gaps) / gaps.sum()
    R = rng.uniform(0.1, 0.8)
    local = np.stack([R * np.cos(theta), R * rng.uniform(0.3, 1.0) * np.sin(theta)], axis=1)
    centre = np.array([rng.uniform(-1, 1), rng.uniform(0.3, 0.7) * h_top, rng.uniform(-1, 1)])
    if tilted == "reach":
        # the occluder's centre between the emitter's lowest and highest vertex, on the side
        # the emitter faces
        nh = geo.area_vector(emit)[[0, 2]]
        centre[[0, 2]] = ec[[0, 2]] + _unit(nh) * rng.uniform(0.3, 1.5) * (ep + eq)
        centre[1] = rng.uniform(emit[:, 1].min(), emit[:, 1].max())
    if mode == "edge-on":
        e = emit[rng.integers(len(emit))]
        u = _unit(e - centre)  # the occluder's plane contains the emitter vertex e
        v = _unit(np.cross(u, rng.normal(size=3)))
    elif mode == "coplanar":
        u, v = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    else:
        n = _unit(rng.normal(size=3))
        u = _unit(np.cross(n, rng.normal(size=3)))
        v = np.cross(n, u)
    dy = local[:, 0] * u[1] + local[:, 1] * v[1]
    span = float(np.ptp(dy))
    if mode in ("generic", "edge-on"):
        # strictly between the receiver and h_top: shrink about the centre if needed
        room = min(centre[1] - 0.05 * h_top, 0.95 * h_top - centre[1])
        m = float(np.abs(dy).max())
        if m > room:
            local *= room / m
    elif mode in ("touching", "cross-receiver", "cross-emitter"):
        limit = 0.9 * h_top
        if span > limit:
            local *= limit / span
    occ = centre + local[:, :1] * u + local[:, 1:] * v
    if mode == "touching":
        low = int(np.argmin(occ[:, 1]))
        occ[:, 1] -= occ[low, 1]  # that vertex exactly on the receiver plane ...
        rho, ang = 0.45 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        target = rho * np.array([math.cos(ang), math.sin(ang)])  # ... and inside the receiver
        occ[:, 0] += target[0] - occ[low, 0]
        occ[:, 2] += target[1] - occ[low, 2]
        occ[low, 1] = 0.0
    elif mode == "coplanar":
        occ[:, 1] = 0.0
    elif mode == "cross-receiver":
        occ[:, 1] -= occ[:, 1].min() + rng.uniform(0.2, 0.8) * np.ptp(occ[:, 1])
    elif mode == "cross-emitter":
        occ[:, 1] += H - (occ[:, 1].min() + rng.uniform(0.2, 0.8) * np.ptp(occ[:, 1]))
    polys = [dict(name="receiver", material="white", vertices=_facing(recv, 1).tolist()),
             dict(name="emitter", material="lamp", vertices=emit.tolist()),
             dict(name="occluder", material="white", vertices=occ.tolist())]
    scene = parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, f"prop-{seed}.toml")
    return scene, dict(recv_centre=np.zeros(3), ru=ru, rv=rv, ra=ra, rb=rb)


def _check_shadow_against_rays(scene, frame, seed):
    """shadow() on the receiver: containment, and ray casting at random receiver points."""
    rng = np.random.default_rng(seed + 1)
    recv, emit, occ = scene.surfaces
    sh = shadow(scene, 0, [1])  # must not raise (strict checks on through conftest)
    size = 2 * max(frame["ra"], frame["rb"])
    # umbra inside penumbra, penumbra inside the receiver
    region = receiver_region(recv, sh.rf)
    outside_pen, outside_recv = (sh.umbra - sh.penumbra).area(), (sh.penumbra - region).area()
    assert outside_pen <= SHADOW_GRID_AREA, f"umbra outside penumbra: {outside_pen!r}"
    assert outside_recv <= SHADOW_GRID_AREA, f"penumbra outside receiver: {outside_recv!r}"
    pen3 = sh.contours("penumbra", "3d")
    umb3 = sh.contours("umbra", "3d")
    for c in pen3 + umb3:
        assert np.abs(c[:, 1]).max() <= 1e-9 * size
        lu, lv = c @ frame["ru"], c @ frame["rv"]
        assert np.all(np.abs(lu) <= frame["ra"] + 1e-8 * size) and np.all(np.abs(lv) <= frame["rb"] + 1e-8 * size)
    # work in (x, z): the receiver is the plane y = 0
    pen = [c[:, [0, 2]] for c in pen3]
    umb = [c[:, [0, 2]] for c in umb3]
    # uniform on the receiver, plus as many in the umbra's and the penumbra's bounding boxes
    # (the latter enlarged by 20 %), kept when on the receiver
    su, sv = rng.uniform(-1, 1, size=(2, N_RECEIVER_POINTS))
    xz = su[:, None] * frame["ra"] * frame["ru"][[0, 2]] + sv[:, None] * frame["rb"] * frame["rv"][[0, 2]]
    for cs, grow in ((umb, 0.0), (pen, 0.2)):
        if cs:
            allc = np.concatenate(cs)
            lo, hi = allc.min(0), allc.max(0)
            lo, hi = lo - grow * (hi - lo), hi + grow * (hi - lo)
            extra = lo + rng.uniform(size=(N_RECEIVER_POINTS, 2)) * (hi - lo)
            keep = (np.abs(extra @ frame["ru"][[0, 2]]) < frame["ra"]) \
                & (np.abs(extra @ frame["rv"][[0, 2]]) < frame["rb"])
            xz = np.concatenate([xz, extra[keep]])
    x = np.stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]], axis=1)
    a, b = _contour_edges(pen + umb)
    far = dist_to_segments(xz, a, b) > BAND * size
    front = (x - emit.outer[0]) @ emit.normal > BAND * size  # points the emitter can light
    in_umbra = inside_even_odd(xz, umb) & far & front
    out_pen = ~inside_even_odd(xz, pen) & far & front
    # 16 emitter points, jittered on a 4 x 4 grid of the rectangle
    e0, e1, e3 = emit.outer[0], emit.outer[1], emit.outer[3]
    g = (np.stack(np.meshgrid(np.arange(4), np.arange(4)), -1).reshape(-1, 2) + rng.uniform(0.05, 0.95, (16, 2))) / 4
    lpts = e0 + g[:, :1] * (e1 - e0) + g[:, 1:] * (e3 - e0)
    tris = np.array([[occ.outer[0], occ.outer[k], occ.outer[k + 1]] for k in range(1, len(occ.outer) - 1)])
    if in_umbra.any():
        hidden = _segment_hits(x[in_umbra], lpts, tris, 1e-12, 1 - 1e-12)
        assert hidden.all(), f"umbra points with a visible emitter point: {x[in_umbra][~hidden.all(1)][:3]}"
    if out_pen.any():
        # the library ignores occluder parts within ray_offset x (emitter height) of the receiver
        # plane and of the emitter point's height (its ray offsets): so does this check, with a
        # factor 2 of margin (the hit height above the receiver plane is t * l_y)
        ro = 2 * tol.ray_offset * float(emit.outer[:, 1].max())
        ly = lpts[:, 1][None, :]
        t_lo = np.broadcast_to(ro / ly, (int(out_pen.sum()), 16))
        t_hi = np.broadcast_to((ly - ro) / ly, (int(out_pen.sum()), 16))
        hidden = _segment_hits(x[out_pen], lpts, tris, t_lo, t_hi)
        bad = x[out_pen][hidden.any(1)][:3]
        assert not hidden.any(), f"points outside the penumbra with a hidden emitter point: {bad}"
    return int(in_umbra.sum()), int(out_pen.sum())


PROPERTY_SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@PROPERTY_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), mode=st.sampled_from(MODES), nverts=st.sampled_from([3, 4]))
def test_shadow_matches_rays_parallel_emitter(seed, mode, nverts):
    """Emitter rectangle parallel to the receiver; occluder triangle or quad generic, touching
    the receiver with one vertex, edge-on (its plane through an emitter vertex), coplanar with
    the receiver, crossing the receiver plane or crossing the emitter plane. shadow() does not
    raise; umbra inside penumbra inside receiver (areas outside within ``SHADOW_GRID_AREA`` of
    the receiver's size squared; contour vertices inside the receiver within 1e-8 of its size);
    at receiver points in the umbra every one of 16
    emitter points is hidden by the occluder, at points outside the penumbra none is (points
    within 1e-6 of the receiver size of a contour skipped)."""
    scene, frame = _configuration(seed, mode, nverts, tilted=False)
    _check_shadow_against_rays(scene, frame, seed)


@PROPERTY_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), mode=st.sampled_from([m for m in MODES if m != "cross-emitter"]),
       nverts=st.sampled_from([3, 4]))
def test_shadow_matches_rays_tilted_emitter(seed, mode, nverts):
    """As above with the emitter tilted by 5 to 45 degrees, the occluder below its lowest
    vertex; receiver points behind the emitter's plane are not checked."""
    scene, frame = _configuration(seed, mode, nverts, tilted=True)
    _check_shadow_against_rays(scene, frame, seed)


@PROPERTY_SETTINGS
@given(seed=st.integers(0, 2**32 - 1), mode=st.sampled_from([m for m in MODES if m != "cross-emitter"]),
       nverts=st.sampled_from([3, 4]))
def test_shadow_matches_rays_tilted_emitter_occluder_at_emitter_heights(seed, mode, nverts):
    """As above with the occluder reaching a height between the emitter's lowest and highest
    vertex: emitter points just above the occluder cast shadow far away, which the hull of the
    vertex projections misses (the general construction of ``shadows.penumbra_general``)."""
    scene, frame = _configuration(seed, mode, nverts, tilted="reach")
    _check_shadow_against_rays(scene, frame, seed)


@pytest.mark.parametrize("mode", MODES)
def test_configurations_cover_the_degenerate_cases(mode):
    """The generator makes what the modes say (checked on a few seeds)."""
    for seed in range(5):
        scene, _ = _configuration(seed, mode, 3 + seed % 2, tilted=False)
        recv, emit, occ = scene.surfaces
        y = occ.outer[:, 1]
        H = emit.outer[0, 1]
        if mode == "generic":
            assert 0 < y.min() and y.max() < H
        elif mode == "touching":
            assert y.min() == 0.0 and np.sum(y == 0.0) == 1 and y.max() < H
            p = occ.outer[np.argmin(y)]
            assert geo.points_in_contour(geo.to_2d(p[None], recv.frame), recv.outer_2d())[0]
        elif mode == "edge-on":
            d = np.abs((emit.outer - occ.outer[0]) @ occ.normal).min()
            assert d < 1e-12 and 0 < y.min() and y.max() < H
        elif mode == "coplanar":
            assert np.all(y == 0.0)
        elif mode == "cross-receiver":
            assert y.min() < 0 < y.max() < H
        elif mode == "cross-emitter":
            assert 0 < y.min() < H < y.max()


def _tilted_scene():
    recv = [[-20, 0, -20], [-20, 0, 20], [20, 0, 20], [20, 0, -20]]  # y = 0, normal +y
    emit = [[0, 1, -0.5], [1, 2, -0.5], [1, 2, 0.5], [0, 1, 0.5]]  # tilted 45 degrees, heights 1 .. 2
    occ = [[1.9, 1.5, -0.2], [2.1, 1.5, -0.2], [2.0, 1.5, 0.2]]  # at height 1.5, in front of the emitter
    polys = [dict(name="receiver", material="white", vertices=recv),
             dict(name="emitter", material="lamp", vertices=emit),
             dict(name="occluder", material="white", vertices=occ)]
    return parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, "tilted.toml")


def test_tilted_emitter_occluder_at_emitter_height():
    """Emitter tilted 45 degrees (vertex heights 1 and 2 above the receiver), a small occluder
    triangle at height 1.5 beside it, in front of its plane. From the emitter point
    ``l = (0.737, 1.737, 0)`` the occluder point ``o = (2, 1.5, 0)`` projects to
    ``x = l + (o - l) l_y / (l_y - o_y) = (9.99, 0, 0)``: ``x`` is partly shadowed, so it must
    lie in the penumbra. The hull of the projections from the emitter's vertices (the two at
    height 2 only: the occluder is above the other two) is a small pentagon around x = 5 that
    misses it: emitter points at heights just above 1.5 cast the occluder's shadow arbitrarily
    far in +x, so the penumbra runs out to the receiver's edge at x = 20, and its width there
    is bounded by the occluder's extent in z seen from the emitter's edges."""
    scene = _tilted_scene()
    recv, emit, occ = scene.surfaces
    l = np.array([0.737, 1.737, 0.0])
    o = np.array([2.0, 1.5, 0.0])
    x = l + (o - l) * l[1] / (l[1] - o[1])
    assert (x - emit.outer[0]) @ emit.normal > 0  # the emitter faces x
    tris = np.array([occ.outer])
    assert _segment_hits(x[None], l[None], tris, 1e-9, 1 - 1e-9)[0, 0]  # o hides l from x
    sh = shadow(scene, 0, [1])
    pen = [c[:, [0, 2]] for c in sh.contours("penumbra", "3d")]
    assert inside_even_odd(x[None, [0, 2]], pen)[0], f"penumbra {pen} misses {x}"
    assert max(c[:, 0].max() for c in pen) == pytest.approx(20.0, abs=1e-6)  # to the receiver's edge
    assert sh.area("umbra") == 0.0  # the lower emitter vertices see past the occluder


def test_general_penumbra_is_the_hull_when_the_occluder_is_below_the_emitter(scene):
    """On triangle-occluder (occluder at half the light's height, below all of it) the general
    construction ``penumbra_general`` and the hull of the vertex projections agree: their
    symmetric difference is under 1e-9 of the floor's unit square (the polygon algebra's grid)."""
    s = scene("triangle-occluder")
    floor, light = s.surface_index("floor"), s.emitters[0]
    rf = ReceiverFrame.of(s.surfaces[floor])
    E = s.surfaces[light]
    n = 0
    for k, surf in enumerate(s.surfaces):
        if k in (floor, light):
            continue
        for piece in surf.convex_pieces():
            for epiece in E.convex_pieces():
                hull, _ = convex_shadow([epiece], piece, rf, E.normal, E.outer[0])
                general = penumbra_general(epiece, geo.clip_convex(piece, E.outer[0], E.normal), rf)
                if general is None:
                    assert hull.area() <= 1e-9
                    continue
                n += 1
                assert (hull - general).area() + (general - hull).area() <= 1e-9
    assert n >= 2  # the two triangles, back to back


# ----------------------------------------------------------------------------
# 6. Emitter clusters
# ----------------------------------------------------------------------------

def test_clusters_vega_room(scene):
    """vega-room's lamp (warm, overhead) and blue_light (blue, far outside) are two clusters."""
    s = scene("vega-room")
    clusters = cluster_emitters(s)
    names = sorted(tuple(sorted(s.surfaces[k].name for k in cl)) for cl in clusters)
    assert names == [("blue_light",), ("lamp",)]


def test_clusters_two_identical_nearby_lamps():
    """Two identical lamps 0.1 apart under a 2 x 2 ceiling-less room floor form one cluster."""
    floor = [[1, 0, -1], [-1, 0, -1], [-1, 0, 1], [1, 0, 1]]
    lamp1 = [[-0.3, 1.5, -0.1], [-0.1, 1.5, -0.1], [-0.1, 1.5, 0.1], [-0.3, 1.5, 0.1]]
    lamp2 = [[0.1, 1.5, -0.1], [0.3, 1.5, -0.1], [0.3, 1.5, 0.1], [0.1, 1.5, 0.1]]
    polys = [dict(name="floor", material="white", vertices=_facing(floor, 1).tolist()),
             dict(name="lamp1", material="lamp", vertices=_facing(lamp1, -1).tolist()),
             dict(name="lamp2", material="lamp", vertices=_facing(lamp2, -1).tolist())]
    s = parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, "two-lamps.toml")
    assert s.emitters == [1, 2]
    assert cluster_emitters(s) == [(1, 2)]


# ----------------------------------------------------------------------------
# The umbra of a non-convex occluder is that of the whole, not the union of its pieces'
# ----------------------------------------------------------------------------

def test_umbra_of_an_occluder_with_a_hole_is_exact():
    """A 6 x 6 plate with a 0.2 x 0.2 hole at height 2, under a 1 x 1 emitter at height 4, all
    centred on the origin. A point o of the plate seen from emitter point e lands on the floor
    at 2 o - e, so the umbra of the full plate is the square of half-side 2 * 3 - 0.5 = 5.5, and
    light through the hole reaches the square of half-side 2 * 0.1 + 0.5 = 0.7. The umbra is
    the first square minus the second: area 11^2 - 1.4^2 = 119.04. The union of the umbras of
    the plate's four convex pieces would miss the seams (the middle pieces are 0.2 wide, too
    narrow for any umbra: [2 (-0.1) + 0.5, 2 (0.1) - 0.5] is empty). The penumbra is the square
    of half-side 2 * 3 + 0.5 = 6.5."""
    plate = [[-3, 2, -3], [-3, 2, 3], [3, 2, 3], [3, 2, -3]]  # facing down (normal -y)
    hole = [[-0.1, 2, -0.1], [0.1, 2, -0.1], [0.1, 2, 0.1], [-0.1, 2, 0.1]]
    polys = [dict(name="floor", material="white", vertices=[[-20, 0, -20], [-20, 0, 20], [20, 0, 20], [20, 0, -20]]),
             dict(name="lamp", material="lamp",
                  vertices=[[-0.5, 4, -0.5], [0.5, 4, -0.5], [0.5, 4, 0.5], [-0.5, 4, 0.5]]),
             dict(name="plate", material="white", vertices=plate, holes=[hole])]
    scene = parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, "plate.toml")
    assert len(scene.surfaces[2].convex_pieces()) == 4
    sh = shadow(scene, 0, [1])
    assert sh.area("umbra") == pytest.approx(11.0 ** 2 - 1.4 ** 2, rel=1e-7)
    assert sh.area("penumbra") == pytest.approx(13.0 ** 2, rel=1e-7)
    contours = sh.contours("umbra", "3d")
    assert len(contours) == 2
    inner = min(contours, key=lambda c: np.ptp(c[:, 0]))
    assert np.abs(inner[:, [0, 2]]).max() == pytest.approx(0.7, abs=1e-7)
    assert np.abs(inner[:, [0, 2]]).min() == pytest.approx(0.7, abs=1e-7)


def _bar_scene():
    """A 6 x 0.2 bar at height 2 under a 1 x 1 emitter at height 4 (both centred on the origin),
    over a floor. A bar point o seen from emitter point e lands on the floor at 2 o - e: the bar's
    edges z = +-0.1 seen from the emitter's edges z = +-0.5 land at z = +-0.3 and +-0.7. The bar is
    narrower than the emitter seen from the floor, so it has no umbra: the light falls from
    |z| = 0.7 to 0.3, stays flat between -0.3 and 0.3 and rises again."""
    bar = [[-3, 2, -0.1], [-3, 2, 0.1], [3, 2, 0.1], [3, 2, -0.1]]  # facing down (normal -y)
    polys = [dict(name="floor", material="white", vertices=[[-20, 0, -20], [-20, 0, 20], [20, 0, 20], [20, 0, -20]]),
             dict(name="lamp", material="lamp",
                  vertices=[[-0.5, 4, -0.5], [0.5, 4, -0.5], [0.5, 4, 0.5], [-0.5, 4, 0.5]]),
             dict(name="bar", material="white", vertices=bar)]
    return parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, "bar.toml")


def _lines_along_x(contours, min_length):
    """The z of every contour edge running along x (``(k, 3)`` contours) longer than ``min_length``."""
    out = []
    for c in contours:
        d = np.roll(c, -1, axis=0) - c
        along = (np.abs(d[:, 2]) < 1e-9) & (np.abs(d[:, 0]) > min_length)
        out += c[along, 2].tolist()
    return np.unique(np.round(out, 5))


def test_a_bar_narrower_than_the_light_gets_its_plateau_lines():
    """The union's penumbra of the bar has only its outer lines (z = +-0.7, no umbra); each
    occluder's vertex shadows (:meth:`Shadow.occluder_regions`) add the plateau's (z = +-0.3),
    to 1e-5 (the polygon algebra's grid on a floor 40 across), and the approximate mesher puts
    triangle edges on them."""
    from radiosity.meshers import build_mesh

    scene = _bar_scene()
    sh = shadow(scene, 0, [1])
    assert sh.area("umbra") == pytest.approx(0.0, abs=1e-9)
    assert list(_lines_along_x(sh.contours("penumbra", "3d"), 4.0)) == [-0.7, 0.7]  # to 1e-5
    regions = sh.occluder_regions()
    contours = [sh.rf.to_3d(np.asarray(c, dtype=float)) for r in regions for c in r.to_polygons()]
    assert list(_lines_along_x(contours, 4.0)) == [-0.7, -0.3, 0.3, 0.7]
    assert sh.occluder_regions(lines=False) and len(sh.occluder_regions(lines=False)) < len(regions)
    for lines, expect in (("union", [-0.7, 0.7]), ("vertex", [-0.7, -0.3, 0.3, 0.7])):
        h = build_mesh(scene, "approx-dm", occluder_lines=lines).hierarchy
        leaves = [e for e in h.leaves if h.surface[e] == 0]
        edges = [h.verts[e, : h.nverts[e]] for e in leaves]
        zs = _lines_along_x(edges, 0.5)
        zs = zs[np.abs(zs) < 1.0]
        assert list(zs) == expect, lines
