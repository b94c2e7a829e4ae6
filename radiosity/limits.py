"""The initial links and the resource limits said before the work: which roots face each other (the
solver links every such pair), and the memory that needs against what the machine has."""

from __future__ import annotations

import numpy as np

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


#: memory per initial link, for the up-front estimate: `benchmarks/scaling.py` measures about 430 B
#: per link, everything included (the peak resident set over the 27-polygon scene's, 2,976 MB
#: against 495 MB for 6.0 million links at 5,007 polygons); with a margin of 2.4 for the
#: refinement's growth and its temporaries
BYTES_PER_LINK = 1024


def available_memory():
    """Bytes of memory available to this process (``MemAvailable``; None where unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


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
