"""A bounding-volume hierarchy over a scene's surfaces' boxes, and the median split it is built by
(also the cluster tree's, :mod:`radiosity.solver.clusters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
        return cls(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), blo, bhi, left, right, start,
                   end, members)

    def query(self, planes, eps=0.0):
        """Surfaces whose boxes are not wholly outside any of ``planes`` (``(F, 4)``: ``n . x <= d``
        inside, by more than ``eps``), sorted, ``(k,) int``."""
        n, d = planes[:, :3], planes[:, 3] + eps
        an = np.abs(n)

        def outside(lo, hi):  # (m, 3) boxes wholly beyond one of the planes, (m,) bool
            c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
            return np.any(c @ n.T - h @ an.T > d, axis=1)

        out = []
        stack = [0]
        while stack:
            k = stack.pop()
            if outside(self.lo[k:k + 1], self.hi[k:k + 1])[0]:
                continue  # the node's box, and everything under it
            if self.left[k] < 0:
                m = self.members[self.start[k]:self.end[k]]
                out.append(m[~outside(self.box_lo[m], self.box_hi[m])])
            else:
                stack += [int(self.left[k]), int(self.right[k])]
        return np.sort(np.concatenate(out)) if out else np.zeros(0, dtype=np.int64)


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
