"""The pipeline (scene -> mesh -> solve -> reconstruct -> render): determinism, stats.json, mesh reuse."""

import numpy as np
import pytest

from radiosity.meshers import DEFAULT_MESHER
from radiosity.pipeline import run
from radiosity.solver.options import SolveOptions

#: entries of stats.json that measure time or memory (they differ between runs)
TIMED = {"time_s", "memory", "refine_s", "solve_s", "seconds", "rays_per_s", "kernel_compile_s", "time_s_segments"}


def _untimed(x):
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if k not in TIMED}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def test_same_seed_same_output(cornell):
    """The same seed gives bit-identical statistics and image; another seed changes the rays."""
    scene, res, _, _ = cornell
    again = run(scene, progress=False)
    assert np.array_equal(res.image, again.image)
    assert _untimed(res.stats.to_json()) == _untimed(again.stats.to_json())
    other = run(scene, options=SolveOptions(seed=1), progress=False)
    assert other.stats.solve.surfaces["floor"].radiosity != res.stats.solve.surfaces["floor"].radiosity


def test_stats_contents(cornell):
    """stats.json carries the mesh, the solve, the display, times per phase and memory."""
    scene, res, _, _ = cornell
    st = res.stats.to_json()
    assert set(st) == {"scene", "scene_hash", "mesh", "solve", "display", "time_s", "memory"}
    assert set(st["time_s"]) == {"mesh", "refine", "solve", "reconstruct", "render", "total"}
    assert st["time_s"]["total"] >= sum(v for k, v in st["time_s"].items() if k != "total")
    assert st["mesh"]["mesher"] == DEFAULT_MESHER and st["mesh"]["roots"] > 0 and "quality" in st["mesh"]
    sv = st["solve"]
    assert sv["residual"] < 1e-6 and sv["links"] > sv["elements"] > 0
    assert sum(s["elements"] for s in sv["surfaces"].values()) == sv["elements"]
    total = sum(s["area"] for s in sv["surfaces"].values())
    assert total == pytest.approx(scene.total_area, rel=1e-8)  # degenerate triangles (1e-10 of a piece) are dropped
    m = st["memory"]
    assert m["run_peak_rss_mb"] >= m["start_rss_mb"] > 0 and m["run_increase_mb"] == pytest.approx(
        m["run_peak_rss_mb"] - m["start_rss_mb"])


def test_a_mesh_serves_several_solves(scene):
    """A mesh passed to run() is solved as built (the solver refines a copy): solving it twice
    gives the image of a run that meshes for itself, bit for bit, and the mesh is unchanged."""
    s = scene("triangle-occluder")
    opts = SolveOptions(bf_eps=1e-3)
    first = run(s, "approx-dm", options=opts, spp=4, progress=False)
    mesh = first.mesh
    n = mesh.hierarchy.n
    again = run(s, mesh, options=opts, spp=4, progress=False)
    assert mesh.hierarchy.n == n < first.solution.hierarchy.n
    assert np.array_equal(first.image, again.image)
    assert again.stats.time_s.mesh == first.stats.time_s.mesh  # the reused mesh's own build time
    with pytest.raises(ValueError, match="mesher_options"):
        run(s, mesh, mesher_options={"merge": 0.02})
