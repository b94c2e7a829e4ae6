"""A bounding-volume hierarchy over a scene's surfaces' boxes, and the median split it is built by
(also the cluster tree's, :mod:`radiosity.solver.clusters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

#: surfaces per leaf of the hierarchy
LEAF_SIZE = 4


@dataclass
class SurfaceBVH:
    """Bounding boxes of a scene's surfaces in a binary hierarchy, as arrays (node 0 the root).

    ``lo, hi``: ``(C, 3)`` node boxes; ``left, right``: ``(C,)`` children (``-1`` at a leaf);
    ``start, end``: a node's surfaces are ``members[start:end]``; ``box_lo, box_hi``: ``(n, 3)``
    the surfaces' own boxes."""

    box_lo: np.ndarray
    box_hi: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    left: np.ndarray
    right: np.ndarray
    start: np.ndarray
    end: np.ndarray
    members: np.ndarray

    @classmethod
    def of(cls, scene):
        """The scene's hierarchy (built on first use, then kept on the scene)."""
        return scene.memo("surface_bvh", lambda sc: cls.build(np.array([s.outer.min(axis=0) for s in sc.surfaces]),
                                                              np.array([s.outer.max(axis=0) for s in sc.surfaces])))

    @classmethod
    def build(cls, lo, hi):
        """From the surfaces' boxes ``(n, 3)``: split at the median of the box centres along the
        axis where they spread most (O(n log n))."""
        members, start, end, left, right = median_split(0.5 * (lo + hi), LEAF_SIZE)
        blo = np.array([lo[members[a:b]].min(axis=0) for a, b in zip(start, end)])
        bhi = np.array([hi[members[a:b]].max(axis=0) for a, b in zip(start, end)])
        return cls(np.ascontiguousarray(lo, dtype=np.float64), np.ascontiguousarray(hi, dtype=np.float64),
                   np.ascontiguousarray(blo, dtype=np.float64), np.ascontiguousarray(bhi, dtype=np.float64), left,
                   right, start, end, members)

    def query(self, planes, eps=0.0):
        """Surfaces whose boxes are not wholly outside any of ``planes`` (``(F, 4)``: ``n . x <= d``
        inside, by more than ``eps``), sorted, ``(k,) int``: a compiled descent (:func:`_query`) that
        skips a node whose box is wholly outside one plane, and everything under it."""
        planes = np.ascontiguousarray(planes, dtype=np.float64)
        out = np.empty(len(self.box_lo), dtype=np.int64)
        k = _query(self.lo, self.hi, self.left, self.right, self.start, self.end, self.members, self.box_lo,
                   self.box_hi, planes, float(eps), out)
        return np.sort(out[:k])


@njit(nogil=True, cache=True)
def _outside(lo, hi, planes, eps):  # pragma: no cover - compiled
    """Whether the box ``lo .. hi`` lies wholly beyond one of ``planes`` by more than ``eps``."""
    for f in range(len(planes)):
        cn = hn = 0.0
        for c in range(3):
            cn += 0.5 * (lo[c] + hi[c]) * planes[f, c]
            hn += 0.5 * (hi[c] - lo[c]) * abs(planes[f, c])
        if cn - hn > planes[f, 3] + eps:
            return True
    return False


@njit(nogil=True, cache=True)
def _query(lo, hi, left, right, start, end, members, box_lo, box_hi, planes, eps, out):  # pragma: no cover - compiled
    """The descent of :meth:`SurfaceBVH.query`: writes the surfaces found into ``out``, returns their number."""
    stack = np.empty(128, dtype=np.int64)
    stack[0] = 0
    top, n = 1, 0
    while top > 0:
        top -= 1
        k = stack[top]
        if _outside(lo[k], hi[k], planes, eps):
            continue
        if left[k] < 0:
            for q in range(start[k], end[k]):
                m = members[q]
                if not _outside(box_lo[m], box_hi[m], planes, eps):
                    out[n] = m
                    n += 1
        else:
            if top + 2 > len(stack):
                stack = np.concatenate((stack, np.empty(len(stack), dtype=np.int64)))
            stack[top] = left[k]
            stack[top + 1] = right[k]
            top += 2
    return n


def median_split(centres, leaf_size):
    """A binary hierarchy over points ``(n, 3)``: each node split at the median along the axis
    where its points spread most, down to ``leaf_size`` points (O(n log n)); node 0 is the root
    and children come after their parents.

    Returns
    -------
    order : (n,) int
        The points in tree order (a node's are ``order[start:end]``).
    start, end, left, right : (C,) int
        ``left, right``: children, ``-1`` at a leaf.
    """
    n = len(centres)
    order = np.arange(n)
    start, end, left, right = [0], [n], [-1], [-1]
    stack = [0]
    while stack:
        k = stack.pop()
        s, e = start[k], end[k]
        if e - s <= leaf_size:
            continue
        idx = order[s:e]
        c = centres[idx]
        ax = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        mid = (e - s) // 2
        order[s:e] = idx[np.argpartition(c[:, ax], mid, kind="introselect")]
        for a, b in ((s, s + mid), (s + mid, e)):
            start.append(a)
            end.append(b)
            left.append(-1)
            right.append(-1)
            stack.append(len(start) - 1)
        left[k], right[k] = len(start) - 2, len(start) - 1
    start, end, left, right = (np.array(x, dtype=np.int64) for x in (start, end, left, right))
    return order, start, end, left, right
