"""The mesher registry: every mesher solves every scene, and every mesh keeps its invariants (leaves
tile each surface, children cover their parent)."""


import numpy as np
import pytest

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.meshers import build_mesh, get_mesher, mesher_names
from radiosity.scene.format import builtin_scenes, load_scene
from radiosity.solver.hierarchical import solve
from radiosity.solver.options import SolveOptions


def _mesher_variants():
    """Every registered mesher with its default options, and once more with each other choice of its
    ``hierarchy`` option (flat roots or trees under them): taken from the registry, so a mesher
    registered later is covered without a change here."""
    for name in mesher_names():
        yield name, {}
        for o in get_mesher(name).options:
            if o.name == "hierarchy":
                for choice in o.choices:
                    if choice != o.default:
                        yield name, {"hierarchy": choice}


#: all 13 variants on both scenes take about 15 s in all on a loaded 2-core machine: none is marked slow
MESHERS = list(_mesher_variants())

XFAIL = {}  # (scene, mesher, hierarchy) -> reason, for known failures


def _mesh_cases():
    for scene_name in ("triangle-occluder", "vega-room"):
        for mesher, opts in MESHERS:
            key = (scene_name, mesher, opts.get("hierarchy", ""))
            marks = [pytest.mark.xfail(strict=True, raises=AssertionError, reason=XFAIL[key])] if key in XFAIL else []
            ident = f"{scene_name}-{mesher}" + (f"-{opts['hierarchy']}" if opts else "")
            yield pytest.param(scene_name, mesher, opts, marks=marks, id=ident)


LEAF_SUM_REL = 1e-7  # polygon algebra snaps to ~2e-9 of the receiver size


@pytest.mark.parametrize("scene_name, mesher, opts", list(_mesh_cases()))
def test_mesh_invariants(scene, scene_name, mesher, opts):
    """Leaves tile every surface: their areas sum to the surface's area within 1e-7 relative;
    every node's children sum to it (``Hierarchy.check_children`` on all nodes with
    children); leaves are convex and counter-clockwise about their surface's normal (3D:
    every corner's edge cross product along the normal >= -1e-9 of the longest edge squared,
    the area vector along the normal)."""
    s = scene(scene_name)
    assert tol.strict  # conftest: the meshers' own invariant checks are on
    h = build_mesh(s, mesher, **opts).hierarchy
    leaves = h.leaves
    sums = np.bincount(h.surface[leaves], weights=h.area[leaves], minlength=len(s.surfaces))
    for k, surf in enumerate(s.surfaces):
        assert sums[k] == pytest.approx(surf.area, rel=LEAF_SUM_REL, abs=0), \
            f"{surf.name}: leaves cover {sums[k]!r} of {surf.area!r} (rel {abs(sums[k] / surf.area - 1):.3g})"
    parents = np.nonzero(h.n_children[: h.n] > 0)[0]
    if len(parents):
        h.check_children(parents)
    normals = np.array([surf.normal for surf in s.surfaces])[h.surface[leaves]]
    for i, n in zip(leaves, normals):
        p = h.verts[i, : h.nverts[i]]
        e = np.roll(p, -1, axis=0) - p
        e = e[np.linalg.norm(e, axis=1) > 0]
        assert len(e) >= 3, f"leaf {i} has fewer than 3 distinct vertices"
        turn = np.cross(e, np.roll(e, -1, axis=0)) @ n
        name = s.surfaces[h.surface[i]].name
        assert turn.min() >= -1e-9 * float((e * e).sum(1).max()), f"leaf {i} of {name} is not convex"
        assert geo.area_vector(p) @ n > 0, f"leaf {i} is not counter-clockwise about its surface's normal"
        assert h.normal[i] @ n > 1 - 1e-9


FAST = {"triangle-occluder", "vega-room"}
#: scenes whose light comes through a gap the uniform grid's elements straddle
LEAKY = {"suite-cove"}


@pytest.mark.parametrize("scene_name", [s if s in FAST else pytest.param(s, marks=pytest.mark.slow)
                                        for s in builtin_scenes(large=False)])
@pytest.mark.parametrize("mesher", mesher_names())
def test_every_mesher_solves_every_scene(scene_name, mesher):
    """Each mesher's hierarchy solves; its leaves cover every surface exactly, and the floor's mean
    radiosity is within 10 % of the uniform mesher's (same scene, same coarse settings; of
    exact-dm's where the grid leaks)."""
    scene = load_scene(scene_name)
    opts = SolveOptions(bf_eps=1e-3)
    sol = solve(scene, build_mesh(scene, mesher), opts, progress=False)
    st = sol.stats
    for name, s in st.surfaces.items():
        # polygon algebra snaps to ~2e-9 of the receiver's size
        assert s.area == pytest.approx(scene.surfaces[scene.surface_index(name)].area, rel=1e-7)
        assert np.all(np.isfinite(s.radiosity))
    assert st.residual < 1e-6
    # the cove's light comes through a 3 cm gap, which the grid's elements straddle: it leaks
    # (+16 % on the floor against the reference, docs/suite.md), so there exact-dm is the baseline
    baseline = "exact-dm" if scene_name in LEAKY else "uniform"
    if mesher == "uniform" and scene_name in LEAKY:
        pytest.xfail("the uniform grid leaks through the cove's gap (docs/suite.md)")
    ref = solve(scene, build_mesh(scene, baseline), opts, progress=False).stats.surfaces["floor"].radiosity
    assert np.allclose(st.surfaces["floor"].radiosity, ref, rtol=0.10)
