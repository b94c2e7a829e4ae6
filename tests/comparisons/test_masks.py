"""Shadow masks through the camera: where the reference is dark, no false penumbra."""


import numpy as np

from radiosity.comparisons.masks import shadow_masks
from radiosity.comparisons.metrics import luminance
from radiosity.references.render import load_reference
from radiosity.scene.format import load_scene


def test_shadow_masks_of_the_triangle_occluder_sit_on_the_floor_and_are_darker():
    """The masks come from the shadow polygons alone; in the path-traced reference the umbra
    pixels must be darker than the penumbra pixels, and those darker than the lit floor (which
    is mostly its far half, so the margin is small). Measured mean luminances: umbra 0.042,
    penumbra 0.127, lit floor 0.140."""
    from radiosity.display.image import surface_labels

    s = load_scene("triangle-occluder")
    m = shadow_masks(s)
    assert [list(c) for c in m.clusters] == [["light"]]
    umb, pen = m.umbra[0], m.penumbra[0]
    assert not (umb & pen).any()
    labels = surface_labels(s)
    floor = [x.name for x in s.surfaces].index("floor")
    assert umb.sum() > 100 and pen.sum() > 5000
    on_floor = (labels == floor) | (labels < 0)
    assert on_floor[umb].all() and on_floor[pen].mean() > 0.99
    lum = luminance(load_reference(s).image)
    lit = (labels == floor) & ~pen & ~umb
    lu, lp, ll = lum[umb].mean(), lum[pen].mean(), lum[lit].mean()
    assert lu < 0.4 * lp and lp < ll, (lu, lp, ll)
    # the umbra sees none of the light: only indirect light, a third of the lit floor at most
    assert lu < 0.35 * ll


def _iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


def test_exact_and_polygon_masks_agree_for_one_convex_occluder():
    """With a single convex occluder the approximate shadow polygons are exact, so both
    constructions give the same masks up to edge pixels (measured IoU: penumbra 0.999,
    umbra 0.99)."""
    s = load_scene("triangle-occluder")
    a, b = shadow_masks(s, method="exact"), shadow_masks(s, method="polygons")
    assert a.method == "exact" and b.method == "polygons"
    assert _iou(a.penumbra[0], b.penumbra[0]) > 0.99
    assert _iou(a.umbra[0], b.umbra[0]) > 0.95


def test_exact_masks_have_no_false_penumbra_where_occluders_meet():
    """The Vega room's blue light seen past the corner of the ceiling and the window wall:
    the union of the two occluders' umbras leaves a false penumbra strip across the back wall
    and the floor (measured 9135 penumbra pixels); the exact masks have only the window's own
    penumbra (measured 3354), and every exact penumbra pixel of the blue light lies on the
    floor, the table or the legs, under the window's light."""
    from radiosity.display.image import surface_labels

    s = load_scene("vega-room")
    a, b = shadow_masks(s, method="exact"), shadow_masks(s, method="polygons")
    names = [x.name for x in s.surfaces]
    k = [list(c) for c in a.clusters].index(["blue_light"])
    assert a.penumbra[k].sum() < 0.5 * b.penumbra[k].sum()
    labels = surface_labels(s)
    lab = labels[a.penumbra[k] & (labels >= 0)]
    where = {names[i] for i in np.unique(lab)}
    assert where <= {"floor"} | {n for n in names if n.startswith(("tabletop", "leg"))}, where
    back = names.index("back_wall")
    assert (labels[b.penumbra[k]] == back).sum() > 500  # the false strip of the polygons


def test_pixel_masks_agree_with_the_meshed_masks(monkeypatch):
    """Past :data:`MESH_MASKS_MAX_POLYGONS` polygons the exact masks label one point per pixel
    (the point each pixel sees, from two renders of the same sample) instead of the faces of the
    full discontinuity mesh: the same exact visibility, sampled at pixels. On the Vega room (two
    emitter clusters) both constructions agree up to edge pixels (measured IoU: penumbra 0.964 and
    0.919, umbra 0.971 and 0.994; the triangle occluder's penumbra 0.989)."""
    from radiosity.comparisons import masks

    s = load_scene("vega-room")
    a = shadow_masks(s)
    monkeypatch.setattr(masks, "MESH_MASKS_MAX_POLYGONS", len(s.surfaces) - 1)
    b = shadow_masks(s)
    assert a.method == b.method == "exact" and "one point per pixel" in b.note and not a.note
    assert [list(c) for c in a.clusters] == [list(c) for c in b.clusters]
    for k in range(len(a.clusters)):
        assert not (b.umbra[k] & b.penumbra[k]).any()
        assert _iou(a.penumbra[k], b.penumbra[k]) > 0.9, k
        assert _iou(a.umbra[k], b.umbra[k]) > 0.95, k
