"""Hierarchical radiosity: closed forms, energy balance, reciprocity, the Cornell box reference, determinism."""

import math

import numpy as np
import pytest

from radiosity.comparisons.metrics import surface_means
from radiosity.elements.formfactor import element_form_factors
from radiosity.meshers import build_mesh
from radiosity.scene.files import box_faces
from radiosity.scene.format import load_scene, parse_scene
from radiosity.solver.hierarchical import solve
from radiosity.solver.options import SolveOptions

CAMERA = dict(origin=[0.0, 0.0, -0.45], target=[0.0, 0.0, 0.0], up=[0.0, 1.0, 0.0], fov=90.0, resolution=[32, 32])


def closed_box(rho=0.5, radiance=1.0):
    """A unit cube, every face facing inward, uniform reflectance and emission."""
    faces = box_faces([0, 0, 0], [1, 1, 1])
    polys = [dict(name=k, material="m", vertices=v[::-1].tolist()) for k, v in faces.items()]
    doc = {"camera": CAMERA, "materials": {"m": dict(reflectance=[rho] * 3, radiance=[radiance] * 3)},
           "polygon": polys}
    return parse_scene(doc, "closed-box.toml")


@pytest.fixture(scope="module")
def box_solution():
    """The classic push gather (``leaf_gather=False``)."""
    box = closed_box()
    return solve(box, build_mesh(box), SolveOptions(bf_eps=5e-5, leaf_gather=False), progress=False)


def test_closed_box_uniform_emission_with_push(box_solution):
    """Closed box, uniform rho and E, the classic push: B = E / (1 - rho) on every surface within 0.5 %.

    Per element the values spread: measured 0.928 .. 1.335 of the exact value, the area-weighted
    mean of |B / exact - 1| 2.7 %. The spread is the hierarchy's piecewise-constant push, not
    form-factor error (``test_closed_box_spread_is_the_push``).
    """
    exact = math.pi * 1.0 / (1 - 0.5)
    for name, s in box_solution.stats.surfaces.items():
        assert np.allclose(s.radiosity, exact, rtol=5e-3), name
    h = box_solution.hierarchy
    b = box_solution.B[h.leaves, 0] / exact
    a = h.area[h.leaves]
    assert 0.9 < b.min() and b.max() < 1.4
    assert (np.abs(b - 1) * a).sum() / a.sum() < 0.035


@pytest.mark.parametrize("rho, radiance", [(0.5, 1.0), (0.8, 2.0)])
def test_closed_box_uniform_everywhere(rho, radiance):
    """Default settings (``leaf_gather``: each leaf evaluates the form factors of the links on its
    ancestors with its own points): the linked sources of every leaf cover the box exactly once,
    so its form factors sum to 1 and B = E / (1 - rho) on every element, within 0.5 %
    (measured: 0.99968 .. 1.00034 at rho 0.5, 0.99935 .. 0.99988 at rho 0.8; the rest is the links
    on the leaf itself, whose form factor comes from the smaller element's quadrature)."""
    box = closed_box(rho, radiance)
    sol = solve(box, build_mesh(box), progress=False)
    exact = math.pi * radiance / (1 - rho)
    h = sol.hierarchy
    b = sol.B[h.leaves] / exact
    assert len(h.leaves) > 300
    assert np.abs(b - 1).max() < 5e-3
    assert sol.stats.rounds[-1].leaf_gather


def _chains(h, L, leaves):
    """For each leaf, the links on its chain of ancestors: ``(row, receiver, source, F)``."""
    recv = np.concatenate([L.i, L.j])
    src = np.concatenate([L.j, L.i])
    f = np.concatenate([L.fij * L.vis, L.fji * L.vis])
    order = np.argsort(recv, kind="stable")
    recv, src, f = recv[order], src[order], f[order]
    lo, hi = np.searchsorted(recv, np.arange(h.n)), np.searchsorted(recv, np.arange(h.n), side="right")
    rows, anc = h.ancestors(leaves)
    cnt = hi[anc] - lo[anc]
    k = np.repeat(lo[anc], cnt) + np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    return np.repeat(rows, cnt), recv[k], src[k], f[k]


def test_closed_box_spread_is_the_push(box_solution):
    """Where the per-element spread of the closed box comes from, on the 10 leaves of largest
    and the 10 of smallest form-factor row sum (own and ancestors' links; measured 0.854 .. 1.532).

    * The sources linked along a leaf's chain of ancestors cover the other five faces exactly
      once: the leaf's own form factors to them (Lambert's formula, exact at each of 16 x 16
      receiver points) sum to 1 within 1e-6.
    * The stored form factors are converged: the chain's sum with each link's form factor
      recomputed on a 16 x 16 grid of its smaller element agrees with the stored sum within
      0.3 % (measured at most 0.14 %).

    So a leaf's row sum differs from 1 because a link accepted at an ancestor gives every leaf
    below it the ancestor's mean form factor (piecewise-constant push), which the B F A oracle
    bounds in transported power, not per element.
    """
    h, L = box_solution.hierarchy, box_solution.links
    leaves = h.leaves
    rows, recv, src, f = _chains(h, L, leaves)
    rowsum = np.bincount(rows, weights=f, minlength=len(leaves))
    assert rowsum.min() < 0.9 and rowsum.max() > 1.2
    pick = np.r_[np.argsort(rowsum)[:10], np.argsort(rowsum)[-10:]]
    sel = np.isin(rows, pick)
    r, i, j, f = rows[sel], recv[sel], src[sel], f[sel]
    leaf = leaves[r]
    own = element_form_factors(h.verts[leaf], h.normal[leaf], h.verts[j], n_points=16)
    cover = np.bincount(r, weights=own, minlength=len(leaves))[pick]
    assert np.allclose(cover, 1.0, rtol=0, atol=1e-6)
    small = h.area[i] <= h.area[j]
    a, b = np.where(small, i, j), np.where(small, j, i)
    g = element_form_factors(h.verts[a], h.normal[a], h.verts[b], n_points=16)
    g = np.where(small, g, g * h.area[j] / h.area[i])  # F(receiver i -> source j)
    acc = np.bincount(r, weights=g, minlength=len(leaves))[pick]
    assert np.allclose(acc, rowsum[pick], rtol=3e-3)


def test_closed_box_energy_balance(box_solution):
    """In a closed enclosure nothing escapes: emitted = absorbed within 1 %."""
    assert np.all(np.abs(box_solution.stats.energy.escaped_fraction) < 0.01)


def test_closed_box_leaf_row_sums(box_solution):
    """Leaf form-factor row sums (own and ancestors' links) average to 1 over the enclosure within 1 %."""
    h, L = box_solution.hierarchy, box_solution.links
    recv = np.concatenate([L.i, L.j])
    f = np.concatenate([L.fij * L.vis, L.fji * L.vis])
    node_sum = np.bincount(recv, weights=f, minlength=h.n)
    leaves = h.leaves
    rows, anc = h.ancestors(leaves)
    leaf_sum = np.bincount(rows, weights=node_sum[anc], minlength=len(leaves))
    a = h.area[leaves]
    assert (leaf_sum * a).sum() / a.sum() == pytest.approx(1.0, abs=0.01)


def test_link_reciprocity_and_independent_estimates():
    """Stored links satisfy A_i F_ij = A_j F_ji; independent one-sided estimates agree within 2 %
    for links whose elements are farther apart than twice their size."""
    box = load_scene("cornell-box")
    sol = solve(box, build_mesh(box), SolveOptions(bf_eps=1e-3), progress=False)
    h, L = sol.hierarchy, sol.links
    assert np.allclose(h.area[L.i] * L.fij, h.area[L.j] * L.fji, rtol=1e-9, atol=0)
    size = np.sqrt(np.maximum(h.area[L.i], h.area[L.j]))
    far = np.linalg.norm(h.centroid[L.i] - h.centroid[L.j], axis=1) > 2 * size
    i, j = L.i[far][:5000], L.j[far][:5000]
    gij = h.area[i] * element_form_factors(h.verts[i], h.normal[i], h.verts[j])
    gji = h.area[j] * element_form_factors(h.verts[j], h.normal[j], h.verts[i])
    ok = gij > 0
    assert np.percentile(np.abs(gij[ok] / gji[ok] - 1), 99) < 0.02


def test_obstructed_parallel_squares():
    """Unit squares one apart with a black 0.5 x 0.5 square halfway between, centred.

    Derivation: from a receiver point x the occluder at height 1/2 projects onto the
    source plane as the unit square centred at (2c - x), c = (0.5, 0.5); what x sees of the
    source is the source minus that square, whose overlap with the source is a rectangle.
    So F_vis(x) = F(x -> source) - F(x -> source n P(x)), both by Lambert's formula, and the
    area form factor is its mean over the receiver (a 200 x 200 midpoint grid: converged to 1e-5).
    The solver, with the source emitting E and the receiver of reflectance rho, must give
    B = rho E F within 2 %.
    """
    from radiosity.elements.formfactor import point_polygon

    g = (np.arange(200) + 0.5) / 200
    xs = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    up = np.array([[0.0, 0.0, 1.0]])
    src = np.array([[0, 0, 1], [0, 1, 1], [1, 1, 1], [1, 0, 1]], float)
    full = point_polygon(np.c_[xs, np.zeros(len(xs))][:, None, :], np.repeat(up, len(xs), 0),
                         np.repeat(src[None], len(xs), 0))[:, 0]
    lo = np.clip(0.5 - xs, 0, 1)  # the projected square spans [2c - x - 1/2, 2c - x + 1/2]
    hi = np.clip(1.5 - xs, 0, 1)
    rect = np.stack([np.c_[lo[:, 0], lo[:, 1]], np.c_[lo[:, 0], hi[:, 1]], np.c_[hi[:, 0], hi[:, 1]],
                     np.c_[hi[:, 0], lo[:, 1]]], 1)
    rect = np.concatenate([rect, np.ones((len(xs), 4, 1))], -1)
    hidden = point_polygon(np.c_[xs, np.zeros(len(xs))][:, None, :], np.repeat(up, len(xs), 0), rect)[:, 0]
    f_exact = float((full - hidden).mean())
    assert 0.05 < f_exact < 0.15

    doc = {"camera": CAMERA,
           "materials": {"e": dict(reflectance=[0.0] * 3, radiance=[1.0] * 3), "r": dict(reflectance=[0.5] * 3),
                         "black": dict(reflectance=[0.0] * 3)},
           "polygon": [dict(name="recv", material="r", vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]),
                       dict(name="src", material="e", vertices=src.tolist()),
                       dict(name="occ", material="black",
                            vertices=[[0.25, 0.25, 0.5], [0.75, 0.25, 0.5], [0.75, 0.75, 0.5], [0.25, 0.75, 0.5]])]}
    sc = parse_scene(doc, "obstructed.toml")
    sol = solve(sc, build_mesh(sc), SolveOptions(bf_eps=1e-4, rays_per_link=64),
                progress=False)
    b = sol.stats.surfaces["recv"].radiosity[0]
    assert b / (0.5 * math.pi) == pytest.approx(f_exact, rel=0.02)


def test_cornell_box_matches_reference(cornell):
    """Default settings (exact-dm, the quadratic display): the image mean and each of the floor,
    ceiling and walls (interior-pixel means, RGB sum) agree with the path-traced reference within
    0.5 %, every other surface seen by at least 1000 pixels within 2 % (measured, seeds 0 / 1 / 2:
    image mean -0.08 / -0.09 / -0.19 %, floor -0.01 / +0.07 / -0.11 %, ceiling -0.37 / -0.29 /
    -0.47 %, walls -0.10 .. -0.34 %; the blocks' sides -0.91 .. +1.47 %; benchmarks/surfaces.py)."""
    scene, res, ref, labels = cornell
    assert res.stats.mesh.mesher == "exact-dm" and res.stats.display.display == "quadratic"
    mean_err = res.image.mean() / ref.image.mean() - 1
    assert abs(mean_err) < 0.005, f"image mean {mean_err:+.4f}"
    r = surface_means(ref.image, labels)
    t = surface_means(res.image, labels)
    room = {"floor", "ceiling", "back_wall", "green_wall", "red_wall", "light"}
    seen = set()
    for k, (rm, n) in r.items():
        if n < 1000:
            continue
        err = t[k][0].sum() / rm.sum() - 1
        name = scene.surfaces[k].name
        seen.add(name)
        assert abs(err) < (0.005 if name in room else 0.02), f"{name}: {err:+.4f}"
    assert room <= seen


def test_a_leaf_gather_that_would_not_fit_gathers_through_the_push_and_says_so(scene, mesh, monkeypatch):
    """When the last solve's leaf gather would need more than half the memory available, the solve
    gathers through the push instead of failing, and its stats say why (the pairs and the figure);
    every surface's mean radiosity stays within 6 % of the leaf gather's (the push's own accuracy:
    measured at most 5.0 %, on a dark side of the short block) and the light absorbed within 1 %."""
    from radiosity.runtime import resources

    s = scene("cornell-box")
    m = mesh(s, "uniform")
    full = solve(s, m, SolveOptions(), progress=False)
    monkeypatch.setattr(resources, "BYTES_PER_LEAF_GATHER_PAIR", 1 << 40)
    pushed = solve(s, m, SolveOptions(), progress=False)
    assert full.stats.leaf_gather_skipped is None
    assert "pairs would need about" in pushed.stats.leaf_gather_skipped
    assert not pushed.stats.rounds[-1].leaf_gather and full.stats.rounds[-1].leaf_gather
    for name, srf in full.stats.surfaces.items():
        a, b = np.array(srf.radiosity), np.array(pushed.stats.surfaces[name].radiosity)
        assert np.all(np.abs(b / np.maximum(a, 1e-12) - 1) < 0.06), name
    a, b = np.array(full.stats.energy.absorbed), np.array(pushed.stats.energy.absorbed)
    assert np.all(np.abs(b / a - 1) < 0.01)
