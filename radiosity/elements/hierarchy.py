"""The element hierarchy: every node a convex polygon, stored as arrays.

Each root belongs to one input surface. A node's children partition it; they
are stored contiguously (``first_child .. first_child + n_children``). Nodes
that a mesher built (a pre-refined tree) and nodes made by the solver's
midpoint subdivision live in the same arrays.
"""

from __future__ import annotations

import numpy as np

from radiosity.elements.formfactor import polygon_vertex_counts, subdivide_midpoint
from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol


class Hierarchy:
    """Growable arrays of convex polygonal elements.

    Attributes (first :attr:`n` rows valid)
    ----------
    verts : (N, V, 3) float
        Padded polygons, counter-clockwise seen from the front.
    nverts : (N,) int
    area : (N,) float
    normal : (N, 3) float
    centroid : (N, 3) float
    surface : (N,) int
        Index of the input surface.
    parent, first_child, n_children, level : (N,) int
        ``-1`` / ``0`` where absent.
    refinable : (N,) bool
        Whether the solver may subdivide the node further.
    region : (N,) int
        A mesher's label of the node (region type; ``-1`` none).
    """

    def __init__(self, width=4, capacity=1024):
        self.V = int(max(width, 4))
        self.n = 0
        self._alloc(capacity)

    _ARRAYS = ("verts", "nverts", "area", "normal", "centroid", "surface", "parent", "first_child", "n_children",
               "level", "refinable", "region")

    def copy(self):
        """An independent copy (the solver refines a copy of a mesh's hierarchy)."""
        out = Hierarchy.__new__(Hierarchy)
        out.V, out.n, out.capacity = self.V, self.n, self.capacity
        for name in self._ARRAYS:
            setattr(out, name, getattr(self, name).copy())
        return out

    def _alloc(self, cap):
        def grow(name, shape, dtype, fill=0):
            old = getattr(self, name, None)
            new = np.full((cap,) + shape, fill, dtype=dtype)
            if old is not None:
                new[: self.n] = old[: self.n]
            setattr(self, name, new)

        grow("verts", (self.V, 3), float)
        grow("nverts", (), np.int64)
        grow("area", (), float)
        grow("normal", (3,), float)
        grow("centroid", (3,), float)
        grow("surface", (), np.int64, -1)
        grow("parent", (), np.int64, -1)
        grow("first_child", (), np.int64, -1)
        grow("n_children", (), np.int64, 0)
        grow("level", (), np.int64, 0)
        grow("refinable", (), bool, True)
        grow("region", (), np.int64, -1)
        self.capacity = cap

    def _reserve(self, k):
        if self.n + k > self.capacity:
            cap = self.capacity
            while cap < self.n + k:
                cap *= 2
            self._alloc(cap)

    def add(self, verts, surface, parent=None, refinable=True, region=-1):
        """Append nodes.

        Parameters
        ----------
        verts : (k, W, 3) float
            Padded convex polygons (``W <= V``).
        surface : (k,) int
        parent : (k,) int, optional
            Parent of each node; siblings must be added together and in one run.
        refinable : bool or (k,) bool
        region : int or (k,) int

        Returns
        -------
        (k,) int
            Indices of the new nodes.
        """
        verts = np.asarray(verts, dtype=float)
        k, W, _ = verts.shape
        if W > self.V:
            raise ValueError(f"polygons with {W} vertices exceed the hierarchy width {self.V}")
        if W < self.V:
            verts = np.concatenate([verts, verts[:, -1:].repeat(self.V - W, 1)], axis=1)
        self._reserve(k)
        idx = np.arange(self.n, self.n + k)
        self.verts[idx] = verts
        self.nverts[idx] = polygon_vertex_counts(verts)
        av = geo.polygon_area_vectors(verts)
        a = np.linalg.norm(av, axis=1)
        self.area[idx] = a
        self.normal[idx] = av / np.where(a > 0, a, 1.0)[:, None]
        self.centroid[idx] = geo.polygon_centroids(verts)
        self.surface[idx] = surface
        self.refinable[idx] = refinable
        self.region[idx] = region
        if parent is not None:
            parent = np.asarray(parent, dtype=np.int64)
            self.parent[idx] = parent
            self.level[idx] = self.level[parent] + 1
            # children of one parent are contiguous
            starts = np.r_[0, np.nonzero(np.diff(parent))[0] + 1]
            ps = parent[starts]
            if len(np.unique(ps)) != len(ps):
                raise ValueError("children of one parent must be added contiguously")
            if np.any(self.n_children[ps] > 0):
                raise ValueError("a node already has children")
            self.first_child[ps] = idx[starts]
            self.n_children[ps] = np.diff(np.r_[starts, k])
        self.n += k
        if tol.strict and parent is not None:
            self.check_children(np.unique(parent))
        return idx

    def subdivide(self, ids):
        """Give each node in ``ids`` midpoint-rule children (those without children yet).

        Returns
        -------
        (k,) int
            The nodes that were subdivided.
        """
        ids = np.unique(np.asarray(ids, dtype=np.int64))
        ids = ids[self.n_children[ids] == 0]
        if len(ids) == 0:
            return ids
        kids, counts = subdivide_midpoint(self.verts[ids])
        C = kids.shape[1]
        mask = np.arange(C)[None, :] < counts[:, None]
        flat = kids[mask]  # row-major: children of each parent contiguous
        parents = np.repeat(ids, counts)
        self.add(flat, self.surface[parents], parent=parents, refinable=True, region=self.region[parents])
        return ids

    def children(self, ids):
        """Children of nodes, as ``(parent_index_in_ids, child)`` arrays."""
        ids = np.asarray(ids, dtype=np.int64)
        cnt = self.n_children[ids]
        rep = np.repeat(np.arange(len(ids)), cnt)
        offs = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        return rep, self.first_child[ids][rep] + offs

    @property
    def leaves(self):
        """Indices of the nodes without children."""
        return np.nonzero(self.n_children[: self.n] == 0)[0]

    @property
    def roots(self):
        return np.nonzero(self.parent[: self.n] < 0)[0]

    def ancestors(self, ids):
        """All ``(row, ancestor)`` pairs, each node being its own ancestor.

        Returns
        -------
        rows : (k,) int
            Position in ``ids``.
        anc : (k,) int
        """
        ids = np.asarray(ids, dtype=np.int64)
        rows, anc = [np.arange(len(ids))], [ids]
        cur = ids.copy()
        r = np.arange(len(ids))
        while True:
            p = self.parent[cur]
            keep = p >= 0
            if not keep.any():
                break
            cur, r = p[keep], r[keep]
            rows.append(r)
            anc.append(cur)
        return np.concatenate(rows), np.concatenate(anc)

    def check_children(self, ids):
        """Strict-mode invariant: children areas sum to their parent's area."""
        rep, kids = self.children(ids)
        sums = np.bincount(rep, weights=self.area[kids], minlength=len(ids))
        bad = np.abs(sums - self.area[ids]) > tol.area_sum * np.maximum(self.area[ids], 1e-300)
        if bad.any():
            i = np.asarray(ids)[bad][0]
            raise AssertionError(f"children of node {i} cover {sums[bad][0]!r}, not its area {self.area[i]!r}")
