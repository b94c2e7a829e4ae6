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
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp

from . import geometry as geo
from .formfactor import element_form_factors, quadrature
from .options import check_fields, option_field
from .progress import Progress
from .stats import EnergyStats, RoundStats, SolveStats, SurfaceStats, VisibilityStats
from .tolerances import tol
from .visibility import Visibility


@dataclass
class SolveOptions:
    """Settings of the hierarchical solver, each an :class:`~radiosity.options.Option` (checked
    when the object is made; the command line's ``radiosity solve`` flags and a variant's
    ``solver`` table are built from these fields)."""

    bf_eps: float = option_field(
        1e-4, "link refinement threshold on a link's transported power, as a fraction of the emitted power "
        "that reaches the scene's surfaces (light leaving through openings does not count; 1 or more "
        "turns the test off for fully visible links)", low=0.0, low_open=True)
    a_eps: float = option_field(
        2e-5, "smallest area the solver subdivides, as a fraction of the scene's total area",
        low=0.0, low_open=True, high=1.0)
    partial_eps: float = option_field(
        0.25, "the threshold of partly visible links is bf_eps times this", low=0.0, low_open=True, high=1.0)
    f_eps: float = option_field(
        1.0, "also refine a link whose form factor (either way) exceeds this, so no link's source subtends "
        "a large solid angle (Hanrahan, Salzman and Aupperle's oracle); 1 disables it", low=0.0, low_open=True)
    rays_per_link: int = option_field(16, "shadow rays per link", low=1, high=4096)
    max_rounds: int = option_field(6, "solve -> refine rounds at most", low=1, high=1000)
    residual: float = option_field(
        1e-6, "Jacobi stops when max |B_new - B| / max |B| falls below this", low=0.0, low_open=True,
        high=1.0, high_open=True)
    max_iterations: int = option_field(5000, "Jacobi iterations per solve at most", low=1)
    max_elements: int = option_field(
        400_000, "refinement stops subdividing past this many elements (a safety net)", low=1)
    seed: int = option_field(0, "seed of the shadow rays and of the display render", low=0, high=2**32 - 1)
    variant: str | None = option_field(
        None, "Mitsuba variant (default: $RADIOSITY_VARIANT, else llvm_ad_rgb)", type=str, nullable=True)
    exact_direct: bool = option_field(
        False, "display direct lighting evaluated exactly at the display's points (the visible part of each "
        "emitter by backprojection, radiosity.direct) plus the hierarchical solution's indirect part")
    leaf_gather: bool = option_field(
        True, "in the last solve each leaf evaluates every link on an ancestor with its own quadrature points "
        "(the link's visibility kept) instead of inheriting the receiver's mean through the push "
        "(False: the classic push)")

    def __post_init__(self):
        check_fields(self, "solver settings")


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


def facing(h, i, j):
    """Whether elements ``i`` and ``j`` have parts strictly in front of each other, ``(m,) bool``."""
    eps = tol.facing * np.sqrt(np.maximum(h.area[i], h.area[j]))
    di = np.einsum("mvk,mk->mv", h.verts[j] - h.centroid[i][:, None, :], h.normal[i]).max(axis=1)
    dj = np.einsum("mvk,mk->mv", h.verts[i] - h.centroid[j][:, None, :], h.normal[j]).max(axis=1)
    return (di > eps) & (dj > eps) & (h.surface[i] != h.surface[j])


def initial_pairs(h):
    """All facing pairs of roots, ``-> (i, j)`` with ``i < j``."""
    r = h.roots
    a, b = np.triu_indices(len(r), k=1)
    i, j = r[a], r[b]
    m = facing(h, i, j)
    return i[m], j[m]


def _strata(m, R, rng):
    """Jittered stratified samples in [0, 1)^2, ``(m, R, 2)``."""
    k = int(math.ceil(math.sqrt(R)))
    cells = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="ij"), -1).reshape(-1, 2)[:R]
    return (cells[None, :, :] + rng.random((m, R, 2))) / k


class _Solver:
    def __init__(self, scene, hierarchy, options, progress=True):
        self.scene, self.opt = scene, options
        self.h = hierarchy
        self.vis = Visibility(scene, options.variant)
        self.progress = progress
        mats = [scene.material_of(s) for s in scene.surfaces]
        self.rho_s = np.array([m.reflectance for m in mats])  # (S, 3)
        self.E_s = np.array([math.pi * m.radiance for m in mats])  # (S, 3)
        self.total_area = scene.total_area
        self.power = float((self.E_s * np.array([s.area for s in scene.surfaces])[:, None]).sum(0).max())
        self.bf_abs = options.bf_eps * self.power  # until set_captured_power()
        self.captured = None
        self.a_min = options.a_eps * self.total_area
        self.offset = self.vis.offset
        self.links = Links()
        self.round = 0
        self.B = self.E_s[self.h.surface[: self.h.n]].copy()
        self.evaluated = 0
        self._ops_key = self._ops = None  # operators() cache

    # -- link evaluation ------------------------------------------------------------------------
    def evaluate(self, i, j):
        """Form factors both ways and visible fractions of pairs ``(i, j)``.

        The shadow rays are launched first; the form factors are computed while they trace.
        """
        h, R = self.h, self.opt.rays_per_link
        # Shadow rays between stratified jittered points of both elements
        rng = np.random.default_rng([self.opt.seed, self.round, self.evaluated])
        x = geo.sample_polygons(h.verts[i], _strata(len(i), R, rng))
        u = _strata(len(i), R, rng)
        u = np.take_along_axis(u, rng.permuted(np.tile(np.arange(R), (len(i), 1)), axis=1)[..., None]
                               .repeat(2, -1), axis=1)
        y = geo.sample_polygons(h.verts[j], u)
        d = y - x
        ok = (np.einsum("mrk,mk->mr", d, h.normal[i]) > 0) & (np.einsum("mrk,mk->mr", d, h.normal[j]) < 0)
        o = x + self.offset * h.normal[i][:, None, :]
        t = y + self.offset * h.normal[j][:, None, :]
        pending = self.vis.launch(o[ok], t[ok])
        # Form factors while the rays trace
        fij = element_form_factors(h.verts[i], h.normal[i], h.verts[j])
        fji = element_form_factors(h.verts[j], h.normal[j], h.verts[i])
        # The quadrature runs over the receiver and the contour integral is exact over the
        # source, so the estimate from the smaller element is the accurate one: take it for
        # both directions (reciprocity A_i F_ij = A_j F_ji).
        ai, aj = h.area[i], h.area[j]
        small_i = ai <= aj
        fij = np.where(small_i, fij, fji * aj / ai)
        fji = np.where(small_i, fij * ai / aj, fji)
        occ = np.ones(ok.shape, dtype=bool)
        occ[ok] = self.vis.collect(pending)
        nok = ok.sum(axis=1)
        vis = np.where(nok > 0, (ok & ~occ).sum(axis=1) / np.maximum(nok, 1), 0.0)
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
        can_i = h.refinable[i] & (h.area[i] > self.a_min)
        can_j = h.refinable[j] & (h.area[j] > self.a_min)
        if h.n >= self.opt.max_elements:
            can_i = can_i & (h.n_children[i] > 0)
            can_j = can_j & (h.n_children[j] > 0)
        pick_i = np.where(h.area[i] >= h.area[j], can_i, can_i & ~can_j)
        pick_j = ~pick_i & can_j
        return np.where(want & pick_i, i, np.where(want & pick_j, j, -1))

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
        """Set the refinement threshold from the emitted power that the evaluated initial links carry."""
        h = self.h
        emit = self.E_s.max(axis=1)[h.surface[: h.n]]
        p = (emit[lk["j"]] * h.area[lk["i"]] * lk["fij"] + emit[lk["i"]] * h.area[lk["j"]] * lk["fji"]) * lk["vis"]
        self.captured = float(p.sum())
        if self.captured > 0:
            self.bf_abs = self.opt.bf_eps * self.captured

    def refine(self, i, j, label, evaluated=None):
        """Refine candidate pairs until every one is accepted as a link.

        ``evaluated``: the candidates' :meth:`evaluate` result, when already known.
        """
        depth = 0
        with Progress(f"refine r{self.round}", enabled=None if self.progress else False) as bar:
            while len(i):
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
        L = self.links
        split = self.decide(L)
        bad = split >= 0
        if not bad.any():
            return 0
        i, j, s = L.i[bad], L.j[bad], split[bad]
        L.keep(~bad)
        ci, cj = self.split_pairs(i, j, s)
        self.refine(ci, cj, f"{int(bad.sum())} links re-refined")
        return int(bad.sum())

    # -- solve ----------------------------------------------------------------------------------
    def operators(self, leaf_gather=False):
        """``(leaves, gather, avg)`` of the current hierarchy and links (cached until they change).

        ``gather`` maps node radiosities ``(N, 3)`` to the irradiance at the leaves ``(L, 3)``,
        ``avg`` leaf radiosities to node radiosities (area-weighted pull).
        """
        h = self.h
        key = (h.n, self.links.version, bool(leaf_gather))
        if self._ops_key == key:
            return self._ops
        N = h.n
        leaves = h.leaves
        rows, anc = h.ancestors(leaves)
        L = len(leaves)
        avg = sp.csr_matrix((h.area[leaves][rows] / h.area[anc], (anc, rows)), shape=(N, L))
        lk = self.links
        recv, src = np.concatenate([lk.i, lk.j]), np.concatenate([lk.j, lk.i])
        f = np.concatenate([lk.fij * lk.vis, lk.fji * lk.vis])
        g = sp.csr_matrix((f, (recv, src)), shape=(N, N))
        if leaf_gather:
            # links on the leaf itself keep their stored form factor; those on its ancestors are
            # evaluated with the leaf's own quadrature points
            own = anc == leaves[rows]
            self_m = sp.csr_matrix((np.ones(int(own.sum())), (rows[own], anc[own])), shape=(L, N))
            up = sp.csr_matrix((np.ones(int((~own).sum())), (rows[~own], anc[~own])), shape=(L, N))
            k = self_m @ g + self.leaf_gather_matrix(leaves, up, recv, src, np.concatenate([lk.vis, lk.vis]))
            k = k.tocsr()
            ops = leaves, (lambda x: k @ x), avg
        else:
            anc_m = sp.csr_matrix((np.ones(len(rows)), (rows, anc)), shape=(L, N))
            ops = leaves, (lambda x: anc_m @ (g @ x)), avg
        self._ops_key, self._ops = key, ops
        return ops

    def leaf_gather_matrix(self, leaves, up, recv, src, vis):
        """``(L, N)`` gather matrix of :attr:`SolveOptions.leaf_gather` for the links on proper
        ancestors: for every leaf and every link whose receiver is an ancestor ``up`` of the leaf,
        the form factor from the leaf (its own quadrature points) to the link's source, times the
        link's visibility."""
        h = self.h
        N = h.n
        vm = sp.csr_matrix((vis + 1e-300, (recv, src)), shape=(N, N))  # keeps fully hidden links' pattern
        pairs = (up @ vm).tocoo()
        keep = pairs.data > 1e-200
        lr, sc, v = pairs.row[keep], pairs.col[keep], pairs.data[keep]
        qp, qw = quadrature(h.verts[leaves])
        f = np.empty(len(lr))

        def block(a):
            sl = slice(a, a + (1 << 15))
            li = leaves[lr[sl]]
            f[sl] = element_form_factors(h.verts[li], h.normal[li], h.verts[sc[sl]],
                                         quad=(qp[lr[sl]], qw[lr[sl]]))

        # numpy releases the GIL inside its loops: blocks on the cores this process may use
        with ThreadPoolExecutor(max_workers=min(8, len(os.sched_getaffinity(0)))) as pool:
            list(pool.map(block, range(0, len(lr), 1 << 15)))
        return sp.csr_matrix((f * np.clip(v, 0.0, 1.0), (lr, sc)), shape=(len(leaves), N))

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
                H = gather(avg @ B)
                Bn = E + rho * H
                res = float(np.abs(Bn - B).max() / max(np.abs(Bn).max(), 1e-300))
                B = Bn
                it += 1
                bar.update(it, f"residual {res:.2e}")
                if res < self.opt.residual:
                    break
        H = gather(avg @ B)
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
    s = _Solver(scene, mesh.hierarchy.copy(), opt, progress)
    t1 = time.perf_counter()
    i, j = initial_pairs(s.h)
    initial_links = len(i)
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
    if opt.leaf_gather:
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
    H = np.zeros((h.n, 3))
    H[leaves] = s.H_leaf
    H_direct = None
    if opt.exact_direct:
        # gathered from the emission alone: the hierarchical estimate of direct lighting
        lv, gather, avg = s.operators(opt.leaf_gather)
        H_direct = np.zeros((h.n, 3))
        H_direct[lv] = gather(avg @ s.E_s[h.surface[lv]])
    return Solution(scene, mesh, h, s.links, s.B, H, opt, stats, H_direct=H_direct)
