"""The penumbra inspector's images: each variant's signed difference from the reference, the
penumbra mask's outline, colour bars, and the inspector's starting window.

The report's page (``templates/report.html.j2``) shows them; the arrays are made by pure
functions, written by :func:`write_inspector`.
"""

from __future__ import annotations

import numpy as np

from radiosity.io.files import write_png

#: the signed relative difference view spans -DIFF_RANGE to +DIFF_RANGE
DIFF_RANGE = 0.25
#: the inspector's pane size (CSS pixels) and its starting magnification
INSPECTOR_PANE = 240
INSPECTOR_ZOOM = 3


def signed_difference(reference, image, *, span=DIFF_RANGE, eps=0.01):
    """``(h, w, 3) uint8``: the luminance's signed relative difference ``(test - ref) / (ref + eps)``,
    clipped to [-span, span], in a diverging colour map (blue darker than the reference, red brighter)."""
    from matplotlib import colormaps

    from .metrics import luminance

    r, t = luminance(reference), luminance(image)
    d = np.clip((t - r) / (np.abs(r) + eps) / span, -1, 1)
    return (colormaps["RdBu_r"](0.5 + 0.5 * d)[..., :3] * 255 + 0.5).astype(np.uint8)


def colour_bar(cmap, width=256, height=14):
    """``(height, width, 3) uint8``: a colour map from left (0) to right (1)."""
    from matplotlib import colormaps

    row = (colormaps[cmap](np.linspace(0, 1, width))[:, :3] * 255 + 0.5).astype(np.uint8)
    return np.repeat(row[None], height, axis=0)


def mask_outline(mask):
    """``(h, w, 4) uint8``: the boundary pixels of ``mask`` (h, w) bool in opaque yellow, the rest
    transparent."""
    from scipy import ndimage

    edge = mask & ~ndimage.binary_erosion(mask, border_value=0)
    out = np.zeros(mask.shape + (4,), np.uint8)
    out[edge] = (255, 220, 0, 255)
    return out


def inspector_view(mask, *, pane=INSPECTOR_PANE, zoom=INSPECTOR_ZOOM):
    """The starting window of the inspector: the ``pane / zoom`` pixel square holding the most
    penumbra pixels, ``{"x", "y", "zoom"}`` (its top-left corner in image pixels)."""
    h, w = mask.shape
    n = max(1, min(h, w, int(pane // zoom)))
    ii = np.pad(mask.astype(np.int64).cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    counts = ii[n:, n:] - ii[:-n, n:] - ii[n:, :-n] + ii[:-n, :-n]
    y, x = np.unravel_index(int(np.argmax(counts)), counts.shape)
    return {"x": int(x), "y": int(y), "zoom": zoom}


def write_inspector(data, ctx, out):
    """The inspector's files under ``out``: each variant's signed difference
    (``variants/NAME/diff.png``), the penumbra outline and the colour bars (``inspector/``);
    ``-> {"view", "outline", "diff_bar", "flip_bar", "range", "panes"}``."""
    from radiosity.io.files import read_exr

    mask = ctx.masks.any_penumbra if ctx.masks.penumbra else np.zeros(ctx.image.shape[:2], bool)
    write_png(out / "inspector" / "outline.png", mask_outline(mask))
    write_png(out / "inspector" / "diff_bar.png", colour_bar("RdBu_r"))
    write_png(out / "inspector" / "flip_bar.png", colour_bar("magma"))
    panes = []
    for r in data["variants"]:
        if r["status"] != "ok" or "exr" not in r.get("files", {}):
            continue
        img = read_exr(out / r["files"]["exr"])
        diff = f"variants/{r['name']}/diff.png"
        write_png(out / diff, signed_difference(ctx.image, img))
        panes.append({"name": r["name"], "image": r["files"]["image"], "diff": diff})
    h, w = ctx.image.shape[:2]
    return {"view": inspector_view(mask), "outline": "inspector/outline.png", "diff_bar": "inspector/diff_bar.png",
            "flip_bar": "inspector/flip_bar.png", "range": DIFF_RANGE, "panes": panes, "width": w, "height": h,
            "pane": INSPECTOR_PANE, "penumbra_pixels": int(mask.sum())}
