"""Hierarchical radiosity (Hanrahan, Salzman and Aupperle 1991) over array-stored elements.

Outline
-------
1. A mesher (:mod:`radiosity.meshers`) builds the element hierarchy's roots (and maybe trees
   under them); the solver refines a copy of it.
2. Initial links join every pair of roots on different surfaces whose fronts
   face each other. A link is an unordered pair ``(i, j)`` carrying both
   one-sided form factors ``F_ij`` (from quadrature on ``i``) and ``F_ji``,
   and their shared visible fraction ``V`` (shadow rays between jittered
   points on both elements).
3. Refinement, in batches: a link is accepted when its transport
   ``max(B_j F_ij V A_i, B_i F_ji V A_j)`` is at most ``bf_eps`` times the
   scene's emitted power (``bf_eps * partial_eps`` when it is partly
   visible); otherwise the larger element (area above ``a_eps`` times the
   scene area) is subdivided and its children linked to the other.
4. Solve by Jacobi iteration with gather and push-pull:
   ``B_leaf = E + rho * Anc (G (Avg B_leaf))``, where ``G`` gathers over
   links, ``Anc`` pushes irradiance down to the leaves and ``Avg`` pulls
   area-weighted radiosity up.
5. Multigridding: re-test every link with the new radiosities, refine what
   fails, solve again, until no link changes.

Radiosity ``B`` is in the units where an emitter of radiance ``L`` has
``B = pi L``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse as sp

from radiosity.elements.formfactor import (
    element_form_factors,
    pair_element_form_factors,
    pair_point_form_factors,
    polygon_vertex_counts,
    quadrature,
)
from radiosity.geometry import polygons as geo
from radiosity.io.runstats import EnergyStats, RoundStats, SolveStats, SurfaceStats, VisibilityStats
from radiosity.runtime import resources
from radiosity.runtime.backend import require_vectorised
from radiosity.runtime.progress import Progress
from radiosity.runtime.resources import check_initial_links
from radiosity.scene.lighting import check_lit
from radiosity.solver import clusters
from radiosity.solver.gather import (
    expand_sources,
    front_rays,
    kernel_gradient,
    moment_applies,
    moment_operator,
    node_radii,
    node_samples,
    regather_rays,
    sampled_visibility,
)
from radiosity.solver.interpolation import interp_refine
from radiosity.solver.links import EVAL_BLOCK, REGATHER_BLOCK, facing, initial_pairs, leaf_gather_pairs
from radiosity.solver.options import SolveOptions
from radiosity.solver.source_shapes import SHAPE_TAU, SourceShapes
from radiosity.solver.state import Links, SolverState

#: in the last gather, a leaf whose radius is below this fraction of its distance from a source
#: takes the form factor at its centroid for its mean over its quadrature points
FAR_LEAF = 0.05


@dataclass
class Solution:
    scene: object
    mesh: object  #: the MeshResult the solve started from (unchanged: the solver refines a copy)
    hierarchy: object  #: the refined element hierarchy
    links: Links
    B: np.ndarray  #: (N, 3) radiosity of every node
    H: np.ndarray  #: (N, 3) irradiance gathered at the leaves (zero elsewhere)
    options: SolveOptions
    stats: SolveStats
    #: (N, 3) the part of ``H`` gathered straight from the emitters' emission (leaves; with
    #: ``options.exact_direct`` only, else None)
    H_direct: np.ndarray = None
    #: the shadow-ray tracer of the solve (the reconstruction traces more rays with it)
    visibility: object = None
    #: (N,) the exposed fraction of every node (the part not covered by a solid standing on it)
    exposure: np.ndarray = None
    #: the last gather's pairs ``(leaves, leaf row, source, weight)``: every leaf's sources (the
    #: links of the leaf and its ancestors, pushed down to parts), weight = visibility x the
    #: source's exposure (the display's point values use them; None with the push)
    gather_pairs: tuple = None
    #: (N, 3) at the leaves, the mean irradiance of each leaf through its gather's links from the
    #: sources' light less their emission (the part the display does not evaluate exactly; None
    #: with the push)
    H_links: np.ndarray = None
    #: the cluster tree and its links (:class:`radiosity.solver.clusters.Clusters`; None without clustering)
    clusters: object = None
    #: the leaf sources' variation of direct light that the last gather took near them
    #: (:class:`radiosity.solver.source_shapes.SourceShapes`; None without the leaf gather or the option)
    shapes: object = None


class _Solver(SolverState):
    """The refinement and the solve over a :class:`~radiosity.solver.state.SolverState` (which
    the clustering and the interpolation refinement take on their own)."""

    def __init__(self, scene, hierarchy, options, progress=True):
        super().__init__(scene, hierarchy, options)
        self.progress = progress
        self.captured = None
        self._ops_key = self._ops = None  # operators() cache
        #: the leaf sources' parts and their constant term of the last gather (leaf_gather_matrix)
        self.shapes, self.shape_term = None, None

    # -- link evaluation ------------------------------------------------------------------------
    def evaluate(self, i, j):
        """Form factors both ways and visible fractions of pairs ``(i, j)``, in blocks of
        :data:`~radiosity.solver.links.EVAL_BLOCK` pairs (the memory held is that of one block)."""
        parts = [self._evaluate(i[a:a + EVAL_BLOCK], j[a:a + EVAL_BLOCK]) for a in range(0, max(len(i), 1), EVAL_BLOCK)]
        return parts[0] if len(parts) == 1 else {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def _evaluate(self, i, j):
        """:meth:`evaluate` of one block. The shadow rays are launched first; the form factors
        are computed while they trace."""
        h, R = self.h, self.opt.rays_per_link
        # Shadow rays between stratified jittered points of both elements
        rng = np.random.default_rng([self.opt.seed, self.round, self.evaluated])
        x = geo.sample_polygons(h.verts[i], geo.stratified_samples(len(i), R, rng))
        u = geo.stratified_samples(len(i), R, rng)
        u = np.take_along_axis(u, rng.permuted(np.tile(np.arange(R), (len(i), 1)), axis=1)[..., None]
                               .repeat(2, -1), axis=1)
        y = geo.sample_polygons(h.verts[j], u)
        # the rays that run front to front, their ends lifted off the surfaces (in order of pair
        # and ray)
        m = len(i)
        ok = np.empty((m, R), dtype=bool)
        o, t = np.empty((m * R, 3)), np.empty((m * R, 3))
        n = front_rays(x, np.arange(m), h.normal[i], y, np.arange(m), h.normal, np.asarray(j, dtype=np.int64),
                       float(self.offset), ok, o, t)
        pending = self.vis.launch(o[:n], t[:n])
        # Form factors while the rays trace. The quadrature runs over the receiver and the
        # contour integral is exact over the source, so the estimate from the smaller element is
        # the accurate one: it alone is computed, and reciprocity (A_i F_ij = A_j F_ji) gives the
        # other direction.
        ai, aj = h.area[i], h.area[j]
        si, sj = np.flatnonzero(ai <= aj), np.flatnonzero(ai > aj)
        fij, fji = np.empty(len(i)), np.empty(len(i))
        fij[si] = element_form_factors(h.verts[i[si]], h.normal[i[si]], h.verts[j[si]])
        fji[sj] = element_form_factors(h.verts[j[sj]], h.normal[j[sj]], h.verts[i[sj]])
        fji[si] = fij[si] * ai[si] / aj[si]
        fij[sj] = fji[sj] * aj[sj] / ai[sj]
        occ = np.ones(ok.shape, dtype=bool)
        occ[ok] = self.vis.collect(pending)
        nok = ok.sum(axis=1)
        vis = np.where(nok > 0, (ok & ~occ).sum(axis=1) / np.maximum(nok, 1), 0.0)
        vis = self.uncover(vis, i, j)
        vis[(fij <= 0) & (fji <= 0)] = 0.0  # nothing to carry
        self.evaluated += len(i)
        return dict(i=i, j=j, fij=fij, fji=fji, vis=vis)

    # -- oracle ---------------------------------------------------------------------------------
    def decide(self, lk):
        """Which pairs to accept, and which element of the others to split.

        ``lk`` holds the arrays of :class:`Links` (a dict or a Links).

        Returns
        -------
        split : (m,) int
            ``-1`` to accept the link, else the element to subdivide.
        """
        g = lk if isinstance(lk, dict) else {k: getattr(lk, k) for k in Links.FIELDS}
        i, j, vis = g["i"], g["j"], g["vis"]
        h = self.h
        self.extend_B()
        bmax = self.B.max(axis=1)
        unoccluded = np.maximum(bmax[j] * g["fij"] * h.area[i], bmax[i] * g["fji"] * h.area[j])
        bf = unoccluded * vis
        partial = (vis > 0) & (vis < 1)
        thresh = np.where(partial, self.bf_abs * self.opt.partial_eps, self.bf_abs)
        # a link whose rays were all blocked may still be partly visible: with R rays its visible
        # fraction is about 1 / (R + 2) at most likely (rule of succession), so it is refined as
        # a partly visible one while that much of its unoccluded transport exceeds the threshold
        hidden = (vis == 0) & (unoccluded / (self.opt.rays_per_link + 2) > self.bf_abs * self.opt.partial_eps)
        want = (bf > thresh) | hidden | (np.maximum(g["fij"], g["fji"]) * vis > self.opt.f_eps)
        can_i, can_j = self.can_split(i), self.can_split(j)
        pick_i = np.where(h.area[i] >= h.area[j], can_i, can_i & ~can_j)
        pick_j = ~pick_i & can_j
        return np.where(want & pick_i, i, np.where(want & pick_j, j, -1))

    def split_pairs(self, i, j, split):
        """Children pairs of the links to refine."""
        h = self.h
        other = np.where(split == i, j, i)
        h.subdivide(split)
        # children of a pre-built tree need the same treatment: they already exist
        rep, kids = h.children(split)
        oth = other[rep]
        m = facing(h, kids, oth)
        return kids[m], oth[m]

    def set_captured_power(self, lk):
        """Set the refinement threshold from the emitted power that the evaluated initial links carry
        (and the cluster links, with clustering)."""
        h = self.h
        emit = self.E_s.max(axis=1)[h.surface[: h.n]]
        p = (emit[lk["j"]] * h.area[lk["i"]] * lk["fij"] + emit[lk["i"]] * h.area[lk["j"]] * lk["fji"]) * lk["vis"]
        self.captured = float(p.sum())
        if self.clusters is not None and len(self.clusters.links):
            apply, _ = self.clusters.operator(self.node_exposure(), per_leaf=False)
            self.captured += float((apply(emit[:, None])[:, 0] * h.area[h.leaves]).sum())
        if self.captured > 0:
            self.bf_abs = self.opt.bf_eps * self.captured

    def refine(self, i, j, label, evaluated=None):
        """Refine candidate pairs until every one is accepted as a link.

        ``evaluated``: the candidates' :meth:`evaluate` result, when already known.
        """
        depth = 0
        with Progress(f"refine r{self.round}", enabled=None if self.progress else False) as bar:
            while len(i):
                if evaluated is None:
                    resources.check_refinement(self.scene, f"round {self.round}, {label}, depth {depth}",
                                               len(self.links), len(i), EVAL_BLOCK)
                lk = evaluated if evaluated is not None else self.evaluate(i, j)
                evaluated = None
                split = self.decide(lk)
                acc = split < 0
                self.links.extend(**{k: v[acc] for k, v in lk.items()})
                i, j = self.split_pairs(i[~acc], j[~acc], split[~acc])
                depth += 1
                bar.update(depth, f"{label}: {len(self.links)} links, {int((self.h.n_children[:self.h.n] == 0).sum())} "
                                  f"elements, {len(i)} candidates", force=True)

    def multigrid_check(self):
        """Re-test accepted links with the current radiosities; refine those that now fail."""
        changed = 0
        if self.clusters is not None and len(self.clusters.links):
            ci, cj, changed = clusters.recheck(self)
            if changed:
                self.refine(ci, cj, f"{changed} cluster links re-refined")
        L = self.links
        split = self.decide(L)
        bad = split >= 0
        if not bad.any():
            return changed
        i, j, s = L.i[bad], L.j[bad], split[bad]
        L.keep(~bad)
        ci, cj = self.split_pairs(i, j, s)
        self.refine(ci, cj, f"{int(bad.sum())} links re-refined")
        return changed + int(bad.sum())

    # -- contact lines --------------------------------------------------------------------------
    def refine_contacts(self):
        """Subdivide the leaves that a contact line crosses (an occluder touching the surface: a D0
        discontinuity) while they are larger than the smallest area refined (``a_eps``).

        An element half under a box averages a lit and a covered part: as a source it then sends
        too little light (its visible fraction and its mean radiosity both count the covered part),
        and it shows a ramp where the image has a step. Meshes with edges on the contact lines
        (``exact-dm``, ``approx-dm``) have no such leaf.

        Returns
        -------
        int
            Leaves subdivided.
        """
        from radiosity.geometry.contacts import interior_contact_segments
        from radiosity.geometry.segment_clip import clip_to_convex

        h, scene = self.h, self.scene
        segs = {k: geo.to_2d(cs.reshape(-1, 3), scene.surfaces[k].frame).reshape(-1, 2, 2)
                for k in range(len(scene.surfaces)) if len(cs := interior_contact_segments(scene, k))}
        total = 0
        while segs:
            leaves = h.leaves
            leaves = leaves[np.isin(h.surface[leaves], list(segs)) & h.refinable[leaves]
                            & (h.area[leaves] > 4 * self.a_min)]
            bad = []
            for k, c2_all in segs.items():
                s = scene.surfaces[k]
                slo, shi = c2_all.min(axis=1), c2_all.max(axis=1)  # the segments' boxes
                for e in leaves[h.surface[leaves] == k]:
                    p2 = geo.to_2d(h.verts[e, : h.nverts[e]], s.frame)
                    # only the segments whose boxes meet the leaf's (widened by more than the clip's
                    # slack) can cross it
                    plo, phi = p2.min(axis=0), p2.max(axis=0)
                    pad = 4e-9 * float((phi - plo).max())
                    near = np.all((slo <= phi + pad) & (shi >= plo - pad), axis=1)
                    if not near.any():
                        continue
                    c2 = c2_all[near]
                    lo, hi = clip_to_convex(c2[:, 0], c2[:, 1], p2)
                    inside = hi - lo > 1e-9
                    if not inside.any():
                        continue
                    # a crossing, not a segment along the leaf's boundary
                    t = 0.5 * (lo[inside] + hi[inside])
                    mid = c2[inside, 0] + t[:, None] * (c2[inside, 1] - c2[inside, 0])
                    if geo.points_in_contour(mid, geo.remove_collinear_2d(p2)).any() and \
                            geo.crosses_convex_interior(p2, mid):
                        bad.append(e)
            if not bad:
                break
            h.subdivide(np.array(bad))
            total += len(bad)
        return total

    # -- solve ----------------------------------------------------------------------------------
    def operators(self, leaf_gather=False):
        """``(leaves, gather, avg)`` of the current hierarchy and links (cached until they change).

        ``gather`` maps node radiosities ``(N, 3)`` to the irradiance at the leaves ``(L, 3)``,
        ``avg`` leaf radiosities to node radiosities (area-weighted pull).
        """
        h = self.h
        cl = self.clusters if self.clusters is not None and len(self.clusters.links) else None
        key = (h.n, self.links.version, None if cl is None else cl.links.version, bool(leaf_gather))
        if self._ops_key == key:
            return self._ops
        N = h.n
        leaves = h.leaves
        rows, anc = h.ancestors(leaves)
        L = len(leaves)
        if cl is not None:
            # the cluster links' irradiance at the leaves (each leaf its own in the last gather)
            apply_cl, _ = cl.operator(self.node_exposure(), per_leaf=leaf_gather)
        # the pull weighs each leaf by its exposed area: a node's radiosity is the mean over the
        # part of it that is not covered by a solid standing on it
        w = h.area[leaves] * self.exposure(leaves)
        wsum = np.bincount(anc, weights=w[rows], minlength=N)
        avg = sp.csr_matrix((w[rows] / np.maximum(wsum[anc], 1e-300), (anc, rows)), shape=(N, L))
        lk = self.links
        recv, src = np.concatenate([lk.i, lk.j]), np.concatenate([lk.j, lk.i])
        # the source's exposed part: the links' visibility is between exposed parts (uncover())
        e = self.node_exposure()
        f = np.concatenate([lk.fij * lk.vis * e[lk.j], lk.fji * lk.vis * e[lk.i]])
        g = sp.csr_matrix((f, (recv, src)), shape=(N, N))
        if leaf_gather:
            # links on the leaf itself keep their stored form factor; those on its ancestors are
            # evaluated with the leaf's own quadrature points
            own = anc == leaves[rows]
            self_m = sp.csr_matrix((np.ones(int(own.sum())), (rows[own], anc[own])), shape=(L, N))
            up = sp.csr_matrix((np.ones(int((~own).sum())), (rows[~own], anc[~own])), shape=(L, N))
            k = self.leaf_gather_matrix(leaves, self_m, up, g, recv, src, np.concatenate([lk.vis, lk.vis]))
            if self.moments is not None:
                C, M1 = self.moments
                ops = leaves, (lambda x: k @ x + C @ (M1 @ x)), avg
            else:
                ops = leaves, (lambda x: k @ x), avg
        else:
            anc_m = sp.csr_matrix((np.ones(len(rows)), (rows, anc)), shape=(L, N))
            ops = leaves, (lambda x: anc_m @ (g @ x)), avg
        if cl is not None:
            base = ops[1]
            ops = leaves, (lambda x: base(x) + apply_cl(x)), avg
        self._ops_key, self._ops = key, ops
        return ops

    def leaf_gather_matrix(self, leaves, own, up, g, recv, src, vis):
        """``(L, N)`` gather matrix of :attr:`SolveOptions.leaf_gather`.

        For every leaf and every link on the leaf (``own``) or on a proper ancestor (``up``), the
        link's source, pushed down to its parts while large seen from the leaf
        (:func:`radiosity.solver.gather.expand_sources`), each part's visibility measured again when
        the link was partly visible; the form factor from the leaf's own quadrature points to each
        part, except for a link on the leaf left whole, which keeps its stored form factor (in
        ``g``). The pairs are kept (:attr:`gather_pairs`) for the display's point values."""
        h = self.h
        N = h.n
        vm = sp.csr_matrix((vis + 1e-300, (recv, src)), shape=(N, N))  # keeps fully hidden links' pattern
        parts = []
        for m, is_own in ((own, True), (up, False)):
            pairs = (m @ vm).tocoo()
            keep = pairs.data > 1e-200
            parts.append((pairs.row[keep], pairs.col[keep], pairs.data[keep], np.full(int(keep.sum()), is_own)))
        lr, sc, v, is_own = (np.concatenate(x) for x in zip(*parts))
        rad = np.linalg.norm(h.verts[leaves] - h.centroid[leaves][:, None, :], axis=2).max(axis=1)
        # every source large seen from the leaf is pushed down, however uniform the previous solve
        # found it: through the push a node whose links all sit on it gives its children one
        # radiosity, which the leaf gather then makes differ
        lr, sc, v, (expanded, is_own) = expand_sources(h, h.centroid[leaves], rad, lr, sc, v, self.opt.source_tau,
                                                        tag=is_own)
        redo = (expanded | ~is_own) & (v > 1e-200) & (v < 1)
        if redo.any():
            # a partly visible link pushed down to the leaf (from an ancestor) or to parts of its
            # source: each pair's visibility is measured again from the leaf, since visibility
            # varies with radiosity over the source and across the receiver (a leaf in the umbra
            # under an occluder sees less of the room than its ancestor's mean)
            R = regather_rays(self.opt.rays_per_link)
            rng = np.random.default_rng([self.opt.seed, 0x5EED, self.round])
            v, todo = v.copy(), np.nonzero(redo)[0]
            for k in (todo[a:a + REGATHER_BLOCK] for a in range(0, len(todo), REGATHER_BLOCK)):
                li = leaves[lr[k]]
                o = node_samples(h, li, R, rng, table=True)
                v[k] = self.uncover(sampled_visibility(self.vis, h, o, h.normal[li], sc[k], R, rng), li, sc[k])
        e = self.node_exposure()
        w = np.clip(v, 0.0, 1.0) * e[sc]
        cl = h.centroid[leaves]
        d = geo.pair_distances(cl, lr, h.centroid, sc)  # each leaf's centroid to its sources'
        self.gather_pairs = (leaves, lr, sc, w)
        qp, qw = quadrature(h.verts[leaves])
        self.shapes, self.shape_term = None, None
        if self.opt.source_shapes:
            # near leaf sources gathered over their parts with their direct light's variation
            R = node_radii(h)
            cand = (h.n_children[sc] == 0) & (R[sc] > SHAPE_TAU * np.maximum(d - rad[lr], 1e-300))
            self.extend_B()
            need = R[sc[cand]] / np.maximum(d[cand] - rad[lr[cand]], 1e-300)
            self.shapes = SourceShapes(self.scene, h, sc[cand], need, self.B - self.E_s[h.surface[:N]], e, R)
            near = np.flatnonzero(self.shapes.near(None, rad[lr], sc, dist=d))
            with ThreadPoolExecutor(max_workers=min(8, len(os.sched_getaffinity(0)))) as pool:
                self.shape_term = self.shapes.element_terms(qp, qw, h.normal[leaves], cl, rad, lr[near], sc[near],
                                                            w[near], len(leaves), pool)
        self.moments = None
        if self.opt.source_moments:
            # each source's first moment of radiosity over its leaves, gathered with the kernel's
            # gradient at the leaf's centroid (sources with no children have none; nor sources too near
            # the leaf for the expansion, radiosity.solver.gather.moment_applies)
            kids = (h.n_children[sc] > 0) & moment_applies(h, None, sc, rad[lr], radii=node_radii(h), dist=d)
            pl, ps = lr[kids], sc[kids]
            gk = kernel_gradient(h.centroid, h.normal, h.centroid, h.normal, rows=leaves[pl], cols=ps)
            gk *= np.clip(v[kids], 0.0, 1.0)[:, None]
            # rows of (L, 3 N) built in order of leaf (a pair's three axes side by side), without
            # the triplets' sort and sum
            order = np.argsort(pl, kind="stable")
            indptr = 3 * np.concatenate([[0], np.cumsum(np.bincount(pl, minlength=len(leaves)))])
            C = sp.csr_matrix((gk[order].ravel(), (3 * ps[order][:, None] + np.arange(3)[None]).ravel(), indptr),
                              shape=(len(leaves), 3 * N))
            wl = h.area[leaves] * self.exposure(leaves)
            self.moments = (C, moment_operator(h, leaves, wl))
        stored = is_own & ~expanded
        f = np.empty(len(lr))
        f[stored] = np.asarray(g[leaves[lr[stored]], sc[stored]]).ravel()
        # a leaf far from the source (its radius under FAR_LEAF of the distance) takes the form
        # factor at its centroid for its mean (the error is of the order of that ratio squared)
        far = ~stored & (rad[lr] < FAR_LEAF * d)
        todo = np.nonzero(~stored & ~far)[0]
        todo_far = np.nonzero(far)[0]

        # the pairs index the leaves' points and the nodes' polygons (nothing copied per pair)
        cen, nrm, counts = cl[:, None, :], h.normal[leaves], polygon_vertex_counts(h.verts)

        def block_far(a):
            sl = todo_far[a:a + (1 << 15)]
            f[sl] = pair_point_form_factors(cen, nrm, lr[sl], h.verts, sc[sl], counts)[:, 0] * w[sl]

        def block(a):
            sl = todo[a:a + (1 << 15)]
            f[sl] = pair_element_form_factors(qp, qw, nrm, lr[sl], h.verts, sc[sl], counts) * w[sl]

        # the form factors' loops hold no GIL: blocks on the cores this process may use
        with ThreadPoolExecutor(max_workers=min(8, len(os.sched_getaffinity(0)))) as pool:
            list(pool.map(block, range(0, len(todo), 1 << 15)))
            list(pool.map(block_far, range(0, len(todo_far), 1 << 15)))
        return sp.csr_matrix((f, (lr, sc)), shape=(len(leaves), N))

    def gathered(self, gather, B, leaf_gather):
        """The irradiance at the leaves from node radiosities ``B``: ``gather(B)``, plus in the
        last gather the near leaf sources' variation of direct light (:attr:`shape_term`, which
        does not depend on ``B``)."""
        H = gather(B)
        if leaf_gather and self.shape_term is not None:
            H = H + self.shape_term
        return H

    def solve(self, B_leaf=None, leaf_gather=False):
        h = self.h
        leaves, gather, avg = self.operators(leaf_gather)
        rho = self.rho_s[h.surface[leaves]]
        E = self.E_s[h.surface[leaves]]
        B = E.copy() if B_leaf is None else B_leaf
        res = math.inf
        it = 0
        with Progress(f"solve r{self.round}", enabled=None if self.progress else False) as bar:
            while it < self.opt.max_iterations:
                H = self.gathered(gather, avg @ B, leaf_gather)
                Bn = E + rho * H
                res = float(np.abs(Bn - B).max() / max(np.abs(Bn).max(), 1e-300))
                B = Bn
                it += 1
                bar.update(it, f"residual {res:.2e}")
                if res < self.opt.residual:
                    break
        H = self.gathered(gather, avg @ B, leaf_gather)
        Bn = np.zeros((h.n, 3))
        Bn[:] = avg @ B
        self.B = Bn
        self.H_leaf = H
        self.leaves = leaves
        self.B_leaf = B
        return it, res


def solve(scene, mesh, options=None, progress=True) -> Solution:
    """Solve ``scene`` with hierarchical radiosity, starting from an initial mesh.

    Parameters
    ----------
    scene : Scene
    mesh : MeshResult
        From :func:`radiosity.meshers.build_mesh`; left unchanged (the solver refines a copy of
        its hierarchy), so one mesh serves several solves.
    options : SolveOptions, optional
    """
    opt = options or SolveOptions()
    require_vectorised(opt.variant, f"scene {scene.name!r}: solve")
    check_lit(scene)
    t1 = time.perf_counter()
    h = mesh.hierarchy.copy()
    clustered = opt.clustering == "on" or (opt.clustering == "auto" and len(h.roots) > clusters.AUTO_ROOTS)
    if not clustered:
        i, j = initial_pairs(h)  # of the roots, which contact refinement keeps
        initial_links = len(i)
        check_initial_links(scene, initial_links, len(h.roots))
    s = _Solver(scene, h, opt, progress)
    if opt.contact_refine:
        s.refine_contacts()
        s.exposure_of_nodes()
    if clustered:
        # from the root cluster's self-link: cluster links, and the element pairs they leave
        i, j = clusters.start(s)
        initial_links = len(i) + len(s.clusters.links)
        check_initial_links(scene, initial_links, len(h.roots), clustered=True)
    first = s.evaluate(i, j)  # once, for the threshold and as the first refinement batch
    s.set_captured_power(first)
    s.refine(i, j, "initial", evaluated=first)
    t_refine = time.perf_counter() - t1
    t_solve = 0.0
    rounds = []
    iterations = 0
    B_leaf = None
    while True:
        t2 = time.perf_counter()
        it, res = s.solve(B_leaf)
        t_solve += time.perf_counter() - t2
        iterations += it
        rounds.append(RoundStats(elements=int(len(s.leaves)), links=2 * len(s.links), iterations=it, residual=res))
        if s.round + 1 >= opt.max_rounds:
            break
        s.round += 1
        t3 = time.perf_counter()
        changed = s.multigrid_check()
        t_refine += time.perf_counter() - t3
        rounds[-1].links_refined_after = changed
        if changed == 0:
            break
        # warm start: new leaves inherit their parent's radiosity
        s.extend_B()
        B_leaf = s.B[s.h.leaves]
    interp_refined = 0
    if opt.interp_eps > 0:
        t3 = time.perf_counter()
        interp_refined = interp_refine(s)
        t_refine += time.perf_counter() - t3
        if interp_refined:
            # the new leaves gather through their ancestors' links
            t2 = time.perf_counter()
            it, res = s.solve(s.B[s.h.leaves])
            t_solve += time.perf_counter() - t2
            iterations += it
            rounds.append(RoundStats(elements=int(len(s.leaves)), links=2 * len(s.links), iterations=it,
                                     residual=res))
    # a leaf gather that would not fit: a result through the push, said, rather than no result
    skipped = opt.leaf_gather and resources.leaf_gather_refusal(leaf_gather_pairs(s.h, s.links.i, s.links.j))
    skipped = skipped or None
    leaf_gather = opt.leaf_gather and skipped is None
    if skipped and progress:
        print(f"[solve] {skipped}", file=sys.stderr, flush=True)
    if leaf_gather:
        # the links are final: one more solve, gathering at the leaves, from the pushed solution
        t2 = time.perf_counter()
        it, res = s.solve(s.B_leaf, leaf_gather=True)
        t_solve += time.perf_counter() - t2
        iterations += it
        rounds.append(RoundStats(elements=int(len(s.leaves)), links=2 * len(s.links), iterations=it, residual=res,
                                 leaf_gather=True))
    h = s.h
    leaves = s.leaves
    area = h.area[leaves]
    rho = s.rho_s[h.surface[leaves]]
    E = s.E_s[h.surface[leaves]]
    emitted = (E * area[:, None]).sum(0)
    absorbed = ((1 - rho) * s.H_leaf * area[:, None]).sum(0)
    surfaces = {}
    for k, surf in enumerate(scene.surfaces):
        m = h.surface[leaves] == k
        a = area[m].sum()
        surfaces[surf.name] = SurfaceStats(area=float(a), elements=int(m.sum()),
                                           radiosity=((s.B_leaf[m] * area[m, None]).sum(0) / max(a, 1e-300)).tolist())
    vis = s.vis
    stats = SolveStats(
        options=asdict(opt), elements=int(len(leaves)), nodes=int(h.n), links=2 * len(s.links),
        initial_links=2 * initial_links, rays=int(vis.rays), iterations=int(iterations),
        residual=float(rounds[-1].residual), rounds=rounds,
        energy=EnergyStats(emitted=emitted.tolist(), captured_by_initial_links=s.captured, absorbed=absorbed.tolist(),
                           escaped_fraction=((emitted - absorbed) / np.maximum(emitted, 1e-300)).tolist()),
        visibility=VisibilityStats(rays=int(vis.rays), seconds=vis.seconds, batches=vis.batches,
                                   rays_per_s=vis.rays / max(vis.seconds, 1e-9), kernel_compile_s=vis.compile_seconds),
        refine_s=t_refine, solve_s=t_solve, surfaces=surfaces)
    stats.link_bytes = int(sum(getattr(s.links, k).nbytes for k in Links.FIELDS))
    if s.clusters is not None:
        stats.cluster_links, stats.clusters = 2 * len(s.clusters.links), len(s.clusters.tree)
        stats.link_bytes += s.clusters.links.nbytes + (s.clusters.operator(s.node_exposure())[1]
                                                       if len(s.clusters.links) else 0)
    H = np.zeros((h.n, 3))
    H[leaves] = s.H_leaf
    stats.leaf_gather_skipped = skipped
    H_links = None
    if leaf_gather:
        lv, gather, _ = s.operators(True)
        H_links = np.zeros((h.n, 3))
        H_links[lv] = s.gathered(gather, s.B - s.E_s[h.surface[: h.n]], True)
    H_direct = None
    if opt.exact_direct:
        # gathered from the emission alone: the hierarchical estimate of direct lighting
        lv, gather, avg = s.operators(leaf_gather)
        H_direct = np.zeros((h.n, 3))
        H_direct[lv] = gather(avg @ s.E_s[h.surface[lv]])
    return Solution(scene, mesh, h, s.links, s.B, H, opt, stats, H_direct=H_direct, visibility=s.vis,
                    exposure=s.node_exposure(), gather_pairs=getattr(s, "gather_pairs", None) if leaf_gather
                    else None, H_links=H_links, clusters=s.clusters,
                    shapes=s.shapes if leaf_gather else None)
