"""Figures of a surface's initial mesh, like those of the report on approximate discontinuity meshing.

One drawing per surface, in the surface's 2D frame (``scene.surfaces[r].frame``):
the leaves of the mesher's hierarchy (element edges in thin dark grey over a
light fill), the penumbra outlined in blue and the umbra in red (per emitter
cluster of :func:`radiosity.visibility.shadows.cluster_emitters`, the union over all
occluders, unsimplified), the surface's outline and holes in black, and a title
with the surface name, the mesher, the element count and the smallest element
angle.

Everything here is a pure function: :func:`surface_drawing` computes the
polylines, :func:`to_svg` and :func:`to_image` render them (the PNG is
rasterised with numpy: anti-aliased lines by distance to the segment, fills with
``skimage.draw.polygon``, the title with a built-in 5x7 bitmap font);
:func:`write_svg`, :func:`to_png` and :func:`write_index` write files atomically.
The picture's y axis is the frame's v axis, pointing up; the aspect ratio is kept.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.io.files import atomic_path, write_png
from radiosity.meshers.quality import element_quality
from radiosity.visibility.shadows import cluster_emitters, shadow

#: Colours (RGB 0-255) and line widths (pixels at the default size) of the layers, back to front.
STYLE = {
    "background": (255, 255, 255),
    "fill": (236, 239, 243),
    "elements": {"color": (85, 85, 85), "width": 1.0},
    "outline": {"color": (0, 0, 0), "width": 1.6},
    "holes": {"color": (0, 0, 0), "width": 1.6},
    "penumbra": {"color": (0, 70, 255), "width": 2.0},
    "umbra": {"color": (225, 0, 0), "width": 2.0},
    "discontinuities": {"color": (0, 150, 70), "width": 1.4},
    "culled": {"color": (255, 150, 0), "width": 1.0},
    "title": (0, 0, 0),
}
#: Layers drawn as closed polylines, back to front.
LAYERS = ("elements", "outline", "holes", "culled", "discontinuities", "penumbra", "umbra")
DEFAULT_SIZE = 800


# ----------------------------------------------------------------------------
# The drawing: polylines in the surface's 2D frame
# ----------------------------------------------------------------------------

def surface_drawing(scene, mesh_result, surface_index, *, clusters=None, label=None):
    """The polylines of one surface's mesh figure, in the surface's 2D frame.

    Parameters
    ----------
    scene : Scene
    mesh_result : MeshResult
        From :func:`radiosity.meshers.build_mesh` (its leaves are drawn).
    surface_index : int
    clusters : list of tuple of int, optional
        Emitter clusters (default :func:`radiosity.visibility.shadows.cluster_emitters`).
    label : str, optional
        What the title calls the mesh (a comparison's variant name; default the mesher's name).

    Returns
    -------
    dict
        ``surface`` (name), ``surface_index``, ``mesher``, ``n_elements``, ``min_angle``
        (degrees, smallest angle of the surface's elements, each measured by its best
        triangulation as in :func:`radiosity.meshers.quality.mesh_quality`; None without elements),
        ``title`` (list of lines), ``bounds`` ((2,) lo, (2,) hi of the surface outline),
        and closed polylines (lists of ``(k, 2)`` float arrays): ``elements`` (one per
        element), ``outline`` (the outer contour), ``holes``, ``penumbra`` and ``umbra``
        (every contour of every emitter cluster's shadow, outer and inner),
        ``discontinuities`` (two-point polylines: the discontinuity segments of a mesher that
        records them, ``exact-dm``'s ``segments``; empty otherwise), ``culled`` (those it left
        out as not worth their elements, drawn in orange).
        ``clusters`` names the emitter clusters whose shadows were drawn.
    """
    r = int(surface_index)
    surf = scene.surfaces[r]
    frame = surf.frame
    h = mesh_result.hierarchy
    leaves = h.leaves
    ids = leaves[h.surface[leaves] == r]
    elements = [geo.to_2d(h.verts[i, : h.nverts[i]], frame) for i in ids]
    min_angle = float(element_quality(h, ids)[0].min()) if len(ids) else None

    if clusters is None:
        clusters = cluster_emitters(scene)
    penumbra, umbra, drawn = [], [], []
    for cl in clusters:
        if r in cl:
            continue
        sh = shadow(scene, r, list(cl))
        pen = sh.contours("penumbra", "2d")
        umb = sh.contours("umbra", "2d")
        penumbra += pen
        umbra += umb
        if pen or umb:
            drawn.append([scene.surfaces[e].name for e in cl])

    segs = (mesh_result.segments or {}).get(r)  # exact-dm: (a, b, degree) in the frame
    discontinuities = [] if segs is None else [np.stack([a, b]) for a, b in zip(segs[0], segs[1])]
    cut = (getattr(mesh_result, "culled", None) or {}).get(r)  # exact-dm: the lines left out
    culled = [] if cut is None else [np.stack([a, b]) for a, b in zip(cut[0], cut[1])]

    outline = surf.outer_2d()
    mesher = mesh_result.stats.mesher
    angle = "-" if min_angle is None else f"{min_angle:.1f}\u00b0"
    title = [f"{surf.name} \u2014 {label or mesher}",
             f"{len(ids)} element{'s' if len(ids) != 1 else ''}, smallest angle {angle}"
             + (f", {len(culled)} line{'s' if len(culled) != 1 else ''} culled (orange)" if culled else "")]
    return {
        "surface": surf.name,
        "surface_index": r,
        "mesher": mesher,
        "n_elements": int(len(ids)),
        "min_angle": min_angle,
        "title": title,
        "bounds": (outline.min(axis=0), outline.max(axis=0)),
        "elements": elements,
        "outline": [outline],
        "holes": surf.holes_2d(),
        "penumbra": penumbra,
        "umbra": umbra,
        "discontinuities": discontinuities,
        "culled": culled,
        "clusters": drawn,
    }


def worth_drawing(drawing):
    """Whether a surface has a penumbra or more than one element (what ``radiosity mesh`` draws)."""
    return bool(drawing["penumbra"]) or drawing["n_elements"] > 1


# ----------------------------------------------------------------------------
# Layout: from the frame to image pixels (y up)
# ----------------------------------------------------------------------------

def _font_scale(size_px):
    """The title font's pixel scale: the 5x7 font at least 14 px tall, legible where a report shows a
    drawing at two thirds of its size."""
    return max(2, int(round(size_px / 180)))


def layout(drawing, size_px=DEFAULT_SIZE):
    """Image size and the frame-to-pixel transform.

    The surface's bounding box, with a margin of 4 % of ``size_px`` on each side, is
    scaled so that its larger side spans ``size_px`` pixels; the title band is added
    above it and the image widened (the plot centred) where the title needs it.

    Returns
    -------
    dict
        ``width``, ``height`` (pixels), ``plot`` ((width, height) of the plot box: its
        larger side is ``size_px``), ``scale`` (pixels per scene unit), ``lo``, ``hi``
        (the bounds), ``x0``, ``y0`` (pixel position of the frame point ``(lo_u, hi_v)``,
        see :func:`to_pixels`), ``title_height``, ``font_scale``, ``margin``.
    """
    size_px = int(size_px)
    lo, hi = (np.asarray(b, dtype=float) for b in drawing["bounds"])
    ext = np.maximum(hi - lo, 1e-300)
    margin = max(2, int(round(0.04 * size_px)))
    scale = (size_px - 2 * margin) / float(ext.max())
    plot_w = int(round(ext[0] * scale)) + 2 * margin
    plot_h = int(round(ext[1] * scale)) + 2 * margin
    fs = _font_scale(size_px)
    lines = [_ascii(t) for t in drawing.get("title", [])]
    title_w = max((len(t) for t in lines), default=0) * 6 * fs + 2 * margin
    title_h = (len(lines) * 9 * fs + margin // 2) if lines else 0
    width = max(plot_w, title_w)
    x0 = (width - plot_w) // 2 + margin
    return {"width": width, "height": plot_h + title_h, "scale": scale, "lo": lo, "hi": hi,
            "x0": float(x0), "y0": float(title_h + margin), "title_height": title_h,
            "font_scale": fs, "margin": margin, "plot": (plot_w, plot_h)}


def to_pixels(points, lay):
    """Frame 2D points to pixel coordinates ``(x right, y down)``, ``(k, 2) -> (k, 2)``.

    The frame's v axis points up in the image (it is flipped for the image rows).
    """
    p = np.asarray(points, dtype=float)
    x = lay["x0"] + (p[:, 0] - lay["lo"][0]) * lay["scale"]
    y = lay["y0"] + (lay["hi"][1] - p[:, 1]) * lay["scale"]
    return np.stack([x, y], axis=1)


# ----------------------------------------------------------------------------
# SVG
# ----------------------------------------------------------------------------

def _rgb(c):
    return f"rgb({c[0]},{c[1]},{c[2]})"


def _points(px):
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in px)


def to_svg(drawing, size_px=DEFAULT_SIZE):
    """The drawing as a standalone SVG document (a string).

    Each layer is a ``<g id="LAYER">`` of ``<polygon>`` elements: one per mesh element
    in ``elements`` (filled with the light fill), one per contour in the others.
    """
    lay = layout(drawing, size_px)
    k = size_px / DEFAULT_SIZE
    W, H = lay["width"], lay["height"]
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}">',
           f'<title>{html.escape(" ".join(drawing.get("title", [])))}</title>',
           f'<rect x="0" y="0" width="{W}" height="{H}" fill="{_rgb(STYLE["background"])}"/>']
    for name in LAYERS:
        st = STYLE[name]
        fill = _rgb(STYLE["fill"]) if name == "elements" else "none"
        out.append(f'<g id="{name}" fill="{fill}" stroke="{_rgb(st["color"])}" '
                   f'stroke-width="{st["width"] * max(k, 0.5):.2f}" stroke-linejoin="round">')
        for c in drawing[name]:
            if len(c) >= 2:
                out.append(f'<polygon points="{_points(to_pixels(c, lay))}"/>')
        out.append("</g>")
    fs = lay["font_scale"]
    for i, line in enumerate(drawing.get("title", [])):
        y = lay["margin"] // 2 + i * 9 * fs + 7 * fs  # baseline of the PNG's glyphs
        out.append(f'<text x="{lay["margin"]}" y="{y}" font-family="sans-serif" font-size="{8 * fs + 2}" '
                   f'fill="{_rgb(STYLE["title"])}">{html.escape(line)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write_svg(drawing, path, size_px=DEFAULT_SIZE):
    """Write :func:`to_svg` atomically to ``path``."""
    text = to_svg(drawing, size_px)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


# ----------------------------------------------------------------------------
# Raster
# ----------------------------------------------------------------------------

def _stroke(cov, a, b, half_width):
    """Coverage of the segment ``a -> b`` (pixel coordinates) of half width ``half_width``,
    max-accumulated into ``cov`` (anti-aliased by the distance of pixel centres to the segment)."""
    H, W = cov.shape
    pad = half_width + 1.0
    x0 = max(int(np.floor(min(a[0], b[0]) - pad)), 0)
    x1 = min(int(np.ceil(max(a[0], b[0]) + pad)), W - 1)
    y0 = max(int(np.floor(min(a[1], b[1]) - pad)), 0)
    y1 = min(int(np.ceil(max(a[1], b[1]) + pad)), H - 1)
    if x1 < x0 or y1 < y0:
        return
    xs = np.arange(x0, x1 + 1, dtype=float) + 0.5
    ys = np.arange(y0, y1 + 1, dtype=float) + 0.5
    px, py = np.meshgrid(xs, ys)
    d = b - a
    L2 = float(d @ d)
    if L2 > 0:
        t = np.clip(((px - a[0]) * d[0] + (py - a[1]) * d[1]) / L2, 0.0, 1.0)
    else:
        t = np.zeros_like(px)
    dist = np.hypot(px - (a[0] + t * d[0]), py - (a[1] + t * d[1]))
    c = np.clip(half_width + 0.5 - dist, 0.0, 1.0)
    sub = cov[y0:y1 + 1, x0:x1 + 1]
    np.maximum(sub, c, out=sub)


def _composite(img, cov, color):
    c = cov[..., None]
    img *= 1.0 - c
    img += c * np.asarray(color, dtype=float)


def to_image(drawing, size_px=DEFAULT_SIZE):
    """Rasterise the drawing, ``-> (height, width, 3) uint8`` (sizes of :func:`layout`)."""
    from skimage.draw import polygon as fill_polygon

    lay = layout(drawing, size_px)
    H, W = lay["height"], lay["width"]
    k = max(size_px / DEFAULT_SIZE, 0.5)
    img = np.empty((H, W, 3), dtype=float)
    img[:] = STYLE["background"]
    # light fill of the elements (pixel centres at +0.5)
    mask = np.zeros((H, W), dtype=bool)
    for c in drawing["elements"]:
        if len(c) >= 3:
            px = to_pixels(c, lay) - 0.5
            rr, cc = fill_polygon(px[:, 1], px[:, 0], shape=(H, W))
            mask[rr, cc] = True
    img[mask] = STYLE["fill"]
    for name in LAYERS:
        st = STYLE[name]
        cov = np.zeros((H, W), dtype=float)
        hw = 0.5 * st["width"] * k
        for c in drawing[name]:
            px = to_pixels(c, lay)
            for i in range(len(px)):
                _stroke(cov, px[i], px[(i + 1) % len(px)], hw)
        _composite(img, cov, st["color"])
    fs = lay["font_scale"]
    cov = np.zeros((H, W), dtype=float)
    for i, line in enumerate(drawing.get("title", [])):
        _text(cov, _ascii(line), lay["margin"], lay["margin"] // 2 + i * 9 * fs, fs)
    _composite(img, cov, STYLE["title"])
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def to_png(drawing, path, size_px=DEFAULT_SIZE):
    """Rasterise the drawing and write it atomically as a PNG at ``path``."""
    write_png(path, to_image(drawing, size_px))
    return Path(path)


# ----------------------------------------------------------------------------
# A 5x7 bitmap font for the PNG titles (upper case, digits, some punctuation)
# ----------------------------------------------------------------------------

_GLYPHS = {
    "A": ".###.|#...#|#...#|#####|#...#|#...#|#...#",
    "B": "####.|#...#|#...#|####.|#...#|#...#|####.",
    "C": ".###.|#...#|#....|#....|#....|#...#|.###.",
    "D": "####.|#...#|#...#|#...#|#...#|#...#|####.",
    "E": "#####|#....|#....|####.|#....|#....|#####",
    "F": "#####|#....|#....|####.|#....|#....|#....",
    "G": ".###.|#...#|#....|#.###|#...#|#...#|.####",
    "H": "#...#|#...#|#...#|#####|#...#|#...#|#...#",
    "I": ".###.|..#..|..#..|..#..|..#..|..#..|.###.",
    "J": "..###|...#.|...#.|...#.|...#.|#..#.|.##..",
    "K": "#...#|#..#.|#.#..|##...|#.#..|#..#.|#...#",
    "L": "#....|#....|#....|#....|#....|#....|#####",
    "M": "#...#|##.##|#.#.#|#.#.#|#...#|#...#|#...#",
    "N": "#...#|#...#|##..#|#.#.#|#..##|#...#|#...#",
    "O": ".###.|#...#|#...#|#...#|#...#|#...#|.###.",
    "P": "####.|#...#|#...#|####.|#....|#....|#....",
    "Q": ".###.|#...#|#...#|#...#|#.#.#|#..#.|.##.#",
    "R": "####.|#...#|#...#|####.|#.#..|#..#.|#...#",
    "S": ".####|#....|#....|.###.|....#|....#|####.",
    "T": "#####|..#..|..#..|..#..|..#..|..#..|..#..",
    "U": "#...#|#...#|#...#|#...#|#...#|#...#|.###.",
    "V": "#...#|#...#|#...#|#...#|#...#|.#.#.|..#..",
    "W": "#...#|#...#|#...#|#.#.#|#.#.#|#.#.#|.#.#.",
    "X": "#...#|#...#|.#.#.|..#..|.#.#.|#...#|#...#",
    "Y": "#...#|#...#|.#.#.|..#..|..#..|..#..|..#..",
    "Z": "#####|....#|...#.|..#..|.#...|#....|#####",
    "0": ".###.|#...#|#..##|#.#.#|##..#|#...#|.###.",
    "1": "..#..|.##..|..#..|..#..|..#..|..#..|.###.",
    "2": ".###.|#...#|....#|...#.|..#..|.#...|#####",
    "3": "#####|...#.|..#..|...#.|....#|#...#|.###.",
    "4": "...#.|..##.|.#.#.|#..#.|#####|...#.|...#.",
    "5": "#####|#....|####.|....#|....#|#...#|.###.",
    "6": "..##.|.#...|#....|####.|#...#|#...#|.###.",
    "7": "#####|....#|...#.|..#..|.#...|.#...|.#...",
    "8": ".###.|#...#|#...#|.###.|#...#|#...#|.###.",
    "9": ".###.|#...#|#...#|.####|....#|...#.|.##..",
    " ": ".....|.....|.....|.....|.....|.....|.....",
    ".": ".....|.....|.....|.....|.....|.##..|.##..",
    ",": ".....|.....|.....|.....|.##..|..#..|.#...",
    "-": ".....|.....|.....|#####|.....|.....|.....",
    "_": ".....|.....|.....|.....|.....|.....|#####",
    ":": ".....|.##..|.##..|.....|.##..|.##..|.....",
    "(": "...#.|..#..|.#...|.#...|.#...|..#..|...#.",
    ")": ".#...|..#..|...#.|...#.|...#.|..#..|.#...",
    "=": ".....|.....|#####|.....|#####|.....|.....",
    "+": ".....|..#..|..#..|#####|..#..|..#..|.....",
    "/": ".....|....#|...#.|..#..|.#...|#....|.....",
    "%": "##...|##..#|...#.|..#..|.#...|#..##|...##",
    "?": ".###.|#...#|....#|...#.|..#..|.....|..#..",
    "\u00b0": ".##..|#..#.|#..#.|.##..|.....|.....|.....",
}
_BITMAPS = {ch: np.array([[c == "#" for c in row] for row in g.split("|")]) for ch, g in _GLYPHS.items()}


def _ascii(text):
    """The title as the font can draw it (upper case; dashes for long dashes; ``?`` for the rest)."""
    t = text.replace("\u2014", "-").replace("\u2013", "-").upper()
    return "".join(ch if ch in _BITMAPS else "?" for ch in t)


def _text(cov, text, x, y, scale):
    """Stamp ``text`` (characters of the font) into ``cov`` with its top left at pixel ``(x, y)``."""
    H, W = cov.shape
    for i, ch in enumerate(text):
        bm = np.kron(_BITMAPS.get(ch, _BITMAPS["?"]), np.ones((scale, scale), dtype=bool))
        cx = x + i * 6 * scale
        h = min(bm.shape[0], H - y)
        w = min(bm.shape[1], W - cx)
        if h <= 0 or w <= 0 or y < 0 or cx < 0:
            continue
        cov[y:y + h, cx:cx + w] = np.maximum(cov[y:y + h, cx:cx + w], bm[:h, :w])


# ----------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------

def file_stem(name, taken=()):
    """A file name for a surface: its name with characters other than letters, digits, ``.``,
    ``_`` and ``-`` replaced by ``_``; a ``-N`` suffix when it is in ``taken``."""
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".") or "surface"
    out, k = stem, 2
    while out in taken:
        out, k = f"{stem}-{k}", k + 1
    return out


def write_index(path, entries, *, title):
    """A static HTML page listing PNG figures (no scripts, no network resources).

    Parameters
    ----------
    entries : list of (png file name relative to the page, caption)
    """
    esc = html.escape
    rows = "\n".join(
        f'<figure><a href="{esc(png)}"><img src="{esc(png)}" alt="{esc(cap)}"></a>'
        f'<figcaption>{esc(cap)}</figcaption></figure>' for png, cap in entries)
    page = f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{esc(title)}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; }}
figure {{ display: inline-block; margin: 0.5em; vertical-align: top; }}
img {{ max-width: 400px; border: 1px solid #ccc; }}
figcaption {{ font-size: 0.9em; max-width: 400px; }}
</style>
</head>
<body>
<h1>{esc(title)}</h1>
<p>Leaves of the mesher's hierarchy; penumbra in blue, umbra in red, surface outline and holes in black.</p>
{rows}
</body>
</html>
"""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return Path(path)
