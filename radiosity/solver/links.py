"""The solver's links before refinement: which elements face each other (the initial links join
every facing pair of roots), the pairs the last gather starts from, and the blocks links are
evaluated in.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry.tolerances import tol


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


def leaf_gather_pairs(h, i, j):
    """The pairs the last solve's leaf gather starts from, counted without listing them: every leaf
    of hierarchy ``h`` with each link ``(i, j)`` on itself or on one of its ancestors."""
    per_node = np.bincount(np.concatenate([i, j]), minlength=h.n)
    _, anc = h.ancestors(h.leaves)
    return int(per_node[anc].sum())
