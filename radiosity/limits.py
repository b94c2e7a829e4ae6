"""The initial links and the resource limits said before the work: which roots face each other (the
solver links every such pair), and the memory that needs against what the machine has."""

from __future__ import annotations

import numpy as np

from .geometry import polygon_area_vectors as geo_area_vectors
from .tolerances import tol


def facing(h, i, j):
    """Whether elements ``i`` and ``j`` have parts strictly in front of each other, ``(m,) bool``."""
    eps = tol.facing * np.sqrt(np.maximum(h.area[i], h.area[j]))
    di = np.einsum("mvk,mk->mv", h.verts[j] - h.centroid[i][:, None, :], h.normal[i]).max(axis=1)
    dj = np.einsum("mvk,mk->mv", h.verts[i] - h.centroid[j][:, None, :], h.normal[j]).max(axis=1)
    return (di > eps) & (dj > eps) & (h.surface[i] != h.surface[j])


def initial_pairs(h):
    """All facing pairs of roots, ``-> (i, j)`` with ``i < j`` (tested in blocks: the memory held is
    that of the pairs found, not of every pair)."""
    r = h.roots
    n = len(r)
    out_i, out_j = [], []
    step = max(1, (1 << 21) // max(n, 1))
    for a0 in range(0, n, step):
        a = np.arange(a0, min(a0 + step, n))
        aa, bb = np.nonzero(np.arange(n)[None, :] > a[:, None])
        i, j = r[a[aa]], r[bb]
        m = facing(h, i, j)
        out_i.append(i[m])
        out_j.append(j[m])
    if not out_i:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(out_i), np.concatenate(out_j)



#: the solver evaluates candidate links in blocks of this many pairs (each holds its rays' end
#: points and its quadrature, a few kB)
EVAL_BLOCK = 1 << 17
#: the last gather measures visibility again in blocks of this many pairs when it has more
REGATHER_BLOCK = 1 << 21


class SizeError(RuntimeError):
    """A solve would need more memory than the machine has (said before the work starts)."""


#: memory per pair of the last solve's leaf gather (a leaf and a link on it or on an ancestor) while
#: it is built: its sources pushed down (about twice the pairs), their indices, visibility, distance,
#: form factor and matrix entry; `benchmarks/scaling.py --random` measures a 300-box room of 56
#: million pairs passing 11 GB before it failed
BYTES_PER_LEAF_GATHER_PAIR = 200


def leaf_gather_pairs(h, i, j):
    """The pairs the last solve's leaf gather starts from, counted without listing them: every leaf
    of hierarchy ``h`` with each link ``(i, j)`` on itself or on one of its ancestors."""
    per_node = np.bincount(np.concatenate([i, j]), minlength=h.n)
    _, anc = h.ancestors(h.leaves)
    return int(per_node[anc].sum())


def leaf_gather_refusal(pairs):
    """Why the last solve's leaf gather of ``pairs`` pairs cannot be built (it would need more
    than half the available memory), or None."""
    need, have = pairs * BYTES_PER_LEAF_GATHER_PAIR, available_memory()
    if have is None or need <= 0.5 * have:
        return None
    return (f"the leaf gather's {pairs:,} pairs would need about {need / 2**30:.1f} GiB of the "
            f"{have / 2**30:.1f} GiB available: the last solve gathered through the push")


#: memory per initial link, for the up-front estimate: `benchmarks/scaling.py` measures about 430 B
#: per link, everything included (the peak resident set over the 27-polygon scene's, 2,976 MB
#: against 495 MB for 6.0 million links at 5,007 polygons); with a margin of 2.4 for the
#: refinement's growth and its temporaries
BYTES_PER_LINK = 1024


def available_memory():
    """Bytes of memory available to this process: the machine's ``MemAvailable``, or less where the
    process's address space is limited (``ulimit -v``): that limit less the space already mapped.
    None where unknown."""
    import resource

    have = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    have = int(line.split()[1]) * 1024
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/status") as f:
                mapped = next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith("VmSize:"))
            have = max(0, soft - mapped) if have is None else min(have, max(0, soft - mapped))
    except (OSError, ValueError, StopIteration):
        pass
    return have


def check_initial_links(scene, n_links, n_roots, clustered=False):
    """Raise :class:`SizeError` when ``n_links`` initial links would not fit in available memory
    (``clustered``: they are the element pairs and cluster links that the clusters' first
    refinement left, counted before the element pairs are evaluated)."""
    need = n_links * BYTES_PER_LINK
    have = available_memory()
    if have is not None and need > 0.8 * have:
        how = ("the clusters' first refinement leaves them (raise bf_eps, or merge small polygons)" if clustered
               else "the hierarchy links every facing pair of pieces: merge small polygons, split the scene or "
                    "turn clustering on")
        raise SizeError(f"scene {scene.name!r} ({scene.path}): its {len(scene.surfaces):,} surfaces in "
                        f"{n_roots:,} convex pieces make {n_links:,} initial links, which need about "
                        f"{need / 2**30:.1f} GiB; {have / 2**30:.1f} GiB is available ({how})")


def lighting_problem(scene):
    """Why nothing in ``scene`` can be lit, or None: no emitter has another surface strictly in front
    of it that faces it back (the test of :func:`facing`, on the surfaces' convex pieces; an
    emitter lights other emitters too). Such a scene solves to its emitters' own light and nothing
    else, and its path-traced image shows only them."""
    verts, nv, owner, normal = scene.convex_piece_arrays()
    valid = np.arange(verts.shape[1])[None, :] < nv[:, None]
    centre = np.einsum("mvk,mv->mk", verts, valid) / nv[:, None]
    scale = np.sqrt(np.linalg.norm(geo_area_vectors(verts), axis=1))
    emitting = np.zeros(len(scene.surfaces), bool)
    emitting[scene.emitters] = True
    for e in np.nonzero(emitting[owner])[0]:
        other = np.nonzero(owner != owner[e])[0]
        ev = verts[e, :nv[e]]
        # a vertex of the other piece in front of the emitter, and an emitter vertex in front of it
        d_r = np.where(valid[other], np.einsum("mvk,k->mv", verts[other] - centre[e], normal[e]), -np.inf).max(axis=1)
        d_e = (np.einsum("vk,mk->mv", ev, normal[other])
               - np.einsum("mk,mk->m", centre[other], normal[other])[:, None]).max(axis=1)
        eps = tol.facing * np.maximum(scale[e], scale[other])
        if np.any((d_r > eps) & (d_e > eps)):
            return None
    if len(scene.surfaces) == len(scene.emitters) == 1:
        return "its only surface is an emitter, with nothing to light"
    return ("its emitters face no other surface: none lies in front of an emitter and faces it (an emitter "
            "shines on its front side only, the side from which its vertices run counter-clockwise)")


def check_lit(scene):
    """Raise :class:`~radiosity.scene.SceneError` naming the scene's file when nothing in it can be
    lit (:func:`lighting_problem`); called before any work."""
    from .scenefiles import SceneError

    why = lighting_problem(scene)
    if why is not None:
        raise SceneError(scene.path, None, f"nothing to light: {why}")


#: Mitsuba renders at most this many samples in one call (its variants index them with 32 bits;
#: past it Mitsuba's own split fails on sample counts it cannot divide)
MAX_RENDER_SAMPLES = 2**32 - 1
#: largest side of a film in pixels (Mitsuba's film sizes are 32-bit integers)
MAX_FILM_SIDE = 2**31 - 1
#: memory per pixel of a render, for the up-front check: the film's channels and weights, the
#: image and its float64 copies, and a reference's two float64 accumulators
RENDER_BYTES_PER_PIXEL = 160


def check_render(width, height, spp, what):
    """Raise :class:`SizeError` when a render of ``width x height`` pixels at ``spp`` samples per
    pixel in one call cannot be held: more samples than Mitsuba renders at once
    (:data:`MAX_RENDER_SAMPLES`), or more memory than is available. ``what`` names the render in
    the message (``"scene 'x': the reference"``)."""
    width, height, spp = int(width), int(height), int(spp)
    if max(width, height) > MAX_FILM_SIDE:
        raise SizeError(f"{what}: a film of {width:,} x {height:,} pixels is over Mitsuba's limit of "
                        f"{MAX_FILM_SIDE:,} pixels a side")
    samples = width * height * max(spp, 1)
    if samples > MAX_RENDER_SAMPLES:
        raise SizeError(f"{what}: {width:,} x {height:,} pixels at {spp:,} samples per pixel make {samples:,} "
                        f"samples in one render, over Mitsuba's limit of {MAX_RENDER_SAMPLES:,} (2^32 - 1); lower "
                        f"the resolution or the samples per pass")
    need = width * height * RENDER_BYTES_PER_PIXEL
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise SizeError(f"{what}: a film of {width:,} x {height:,} pixels needs about {need / 2**30:.1f} GiB "
                        f"({RENDER_BYTES_PER_PIXEL} B a pixel); {have / 2**30:.1f} GiB is available")
