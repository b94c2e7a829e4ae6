"""The state of one solve that its stages share.

:class:`SolverState` holds what the element refinement and the solve
(:mod:`radiosity.solver.hierarchical`), the clustering (:mod:`radiosity.solver.clusters`) and
the interpolation refinement (:mod:`radiosity.solver.interpolation`) read and extend: the scene,
the element hierarchy being refined, the options, the shadow-ray tracer, the links, the nodes'
radiosity and the refinement threshold, with the few operations on them that every stage needs
(which elements may split, the radiosity of new nodes, the exposed fraction of elements). The
clustering and the interpolation refinement take a :class:`SolverState` and nothing more; the
solver's own refinement and solve (``hierarchical._Solver``) build on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from radiosity.elements.formfactor import quadrature
from radiosity.visibility.rays import Visibility


@dataclass
class Links:
    """Unordered element pairs with both one-sided form factors and their visibility."""

    i: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    j: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    fij: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fji: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vis: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: bumped by every change (cache key of the solver's operators)
    version: int = 0

    def __len__(self):
        return len(self.i)

    FIELDS = ("i", "j", "fij", "fji", "vis")

    def extend(self, **arrays):
        for k in self.FIELDS:
            setattr(self, k, np.concatenate([getattr(self, k), arrays[k]]))
        self.version += 1

    def keep(self, mask):
        for k in self.FIELDS:
            setattr(self, k, getattr(self, k)[mask])
        self.version += 1


class SolverState:
    """What the stages of one solve share.

    Attributes
    ----------
    scene : Scene
    h : radiosity.elements.hierarchy.Hierarchy
        The hierarchy being refined (the solver's copy of the mesh's).
    opt : SolveOptions
    vis : Visibility
        The shadow-ray tracer (``offset``: how far its rays' ends are lifted off the surfaces).
    rho_s, E_s : (S, 3) float
        Per surface, its reflectance and its emitted radiosity (``pi L``).
    total_area : float
    links : Links
        The element links accepted so far.
    B : (N, 3) float
        Every node's radiosity (:meth:`extend_B` gives new nodes their parent's).
    bf_abs : float
        The refinement threshold on a link's transport (``bf_eps`` times the emitted power, then
        times the power the initial links capture).
    a_min : float
        The smallest area an element is split down to (``a_eps`` times the scene's area).
    round : int
        The multigridding round (0: the initial refinement).
    evaluated : int
        Pairs evaluated so far by shadow rays (each batch's random stream is seeded by it).
    clusters : radiosity.solver.clusters.Clusters or None
        The cluster tree and its links, with clustering (set by :func:`radiosity.solver.clusters.start`).
    """

    def __init__(self, scene, hierarchy, options):
        from radiosity.geometry.contacts import contact_segments

        self.scene, self.opt, self.h = scene, options, hierarchy
        self.vis = Visibility(scene, options.variant)
        self.offset = self.vis.offset
        mats = [scene.material_of(s) for s in scene.surfaces]
        self.rho_s = np.array([m.reflectance for m in mats])  # (S, 3)
        self.E_s = np.array([math.pi * m.radiance for m in mats])  # (S, 3)
        self.total_area = scene.total_area
        self.power = float((self.E_s * np.array([s.area for s in scene.surfaces])[:, None]).sum(0).max())
        self.bf_abs = options.bf_eps * self.power  # until the solver sets it from the captured power
        self.a_min = options.a_eps * self.total_area
        self.links = Links()
        self.round = 0
        self.evaluated = 0
        self.B = self.E_s[self.h.surface[: self.h.n]].copy()
        self.clusters = None
        self.contact_surfaces = [k for k in range(len(scene.surfaces)) if len(contact_segments(scene, k))]
        self._exposure = np.zeros(0)  # exposure() per node, NaN: not known

    def can_split(self, x):
        """Whether elements ``x`` may be subdivided (or have children already), ``(m,) bool``."""
        h = self.h
        ok = h.refinable[x] & (h.area[x] > self.a_min)
        if h.n >= self.opt.max_elements:
            ok &= h.n_children[x] > 0
        return ok

    def extend_B(self):
        """Give nodes created since the last solve their parent's radiosity."""
        h, old = self.h, len(self.B)
        if old == h.n:
            return
        B = np.zeros((h.n, 3))
        B[:old] = self.B
        new = np.arange(old, h.n)
        for lvl in np.unique(h.level[new]):
            sel = new[h.level[new] == lvl]
            B[sel] = B[h.parent[sel]]
        self.B = B

    def node_exposure(self):
        """:meth:`exposure` of every node, ``(N,)`` (1 where no contact line is)."""
        h = self.h
        if not self.contact_surfaces:
            return np.ones(h.n)
        return self.exposure(np.arange(h.n))

    def exposure_of_nodes(self):
        """:meth:`exposure` of every leaf, then of every node as the area-weighted mean of its
        leaves' (done once the contact lines are resolved: later nodes are leaves when first
        asked, and inherit or measure theirs)."""
        h = self.h
        if not self.contact_surfaces:
            return
        leaves = h.leaves
        e = self.exposure(leaves)
        rows, anc = h.ancestors(leaves)
        a = h.area[leaves]
        num = np.bincount(anc, weights=(a * e)[rows], minlength=h.n)
        den = np.bincount(anc, weights=a[rows], minlength=h.n)
        self._exposure = np.where(den > 0, num / np.maximum(den, 1e-300), 1.0)

    def exposure(self, leaves):
        """The exposed fraction of each leaf's area, ``(len(leaves),)``: 1 but on surfaces with
        contact lines, where a quadrature point whose every test direction (the normal and a ring
        of directions 10 degrees above the surface) meets a back face lies inside a solid standing
        on the surface (a covered region: it neither receives nor sends light)."""
        h = self.h
        ef = np.ones(len(leaves))
        if not self.contact_surfaces:
            return ef
        if len(self._exposure) < h.n:
            self._exposure = np.concatenate([self._exposure, np.full(h.n - len(self._exposure), np.nan)])
        known = self._exposure[leaves]
        todo = np.isnan(known) & np.isin(h.surface[leaves], self.contact_surfaces)
        # children of a wholly exposed or wholly covered node are as their parent
        par = h.parent[leaves]
        pe = np.where(par >= 0, self._exposure[np.maximum(par, 0)], np.nan)
        inherit = todo & ((pe == 0.0) | (pe == 1.0))
        self._exposure[leaves[inherit]] = pe[inherit]
        todo &= ~inherit
        if todo.any():
            ids = leaves[todo]
            pts, wq = quadrature(h.verts[ids])
            m, C, _ = pts.shape
            n = h.normal[ids]
            t1 = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
            t1 /= np.maximum(np.linalg.norm(t1, axis=1, keepdims=True), 1e-300)
            t2 = np.cross(n, t1)
            az = np.arange(8) * (np.pi / 4)
            el = math.radians(10.0)
            dirs = np.concatenate([n[:, None, :], (math.cos(el) * (np.cos(az)[None, :, None] * t1[:, None, :]
                                                                     + np.sin(az)[None, :, None] * t2[:, None, :])
                                                   + math.sin(el) * n[:, None, :])], axis=1)  # (m, 9, 3)
            K = dirs.shape[1]
            o = (pts + self.offset * n[:, None, :])[:, :, None, :].repeat(K, 2)
            d = dirs[:, None, :, :].repeat(C, 1)
            back = self.vis.backfacing(o.reshape(-1, 3), d.reshape(-1, 3)).reshape(m, C, K).all(axis=2)
            self._exposure[ids] = (wq * ~back).sum(axis=1)
        out = self._exposure[leaves]
        return np.where(np.isnan(out), 1.0, out)

    def uncover(self, vis, i, j):
        """Visible fractions measured between whole elements ``i`` and ``j``, turned into those
        between their exposed parts: the rays that start or end in a covered region are all
        blocked, so the fraction is divided by the product of the two exposures (see
        :meth:`exposure`; the exposed-area pull gives the sources' radiosity over the same part)."""
        if not self.contact_surfaces:
            return vis
        e = self.exposure(i) * self.exposure(j)
        return np.where(e > 0, np.minimum(vis / np.maximum(e, 1e-300), 1.0), 0.0)
