"""Scene -> mesh -> solve -> reconstruct -> render: the one path every command and the comparison take."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radiosity.display.image import render_reconstruction
from radiosity.display.reconstruct import Reconstruction, reconstruct
from radiosity.io.files import atomic_dir, tonemap, write_exr, write_json, write_ply, write_png
from radiosity.io.runstats import DisplayStats, MemoryMeter, RunStats, Timings
from radiosity.meshers import DEFAULT_MESHER, MeshResult, build_mesh
from radiosity.options import DEFAULT_DISPLAY
from radiosity.scene.lighting import check_lit
from radiosity.solver.hierarchical import Solution, solve
from radiosity.solver.options import SolveOptions


@dataclass
class Result:
    solution: Solution
    reconstruction: Reconstruction
    image: np.ndarray  #: (h, w, 3) float32 linear radiance through the scene camera
    stats: RunStats

    @property
    def mesh(self) -> MeshResult:
        """The initial mesh (reusable for further solves of the same scene)."""
        return self.solution.mesh


def run(scene, mesh=DEFAULT_MESHER, *, mesher_options=None, options=None, display=DEFAULT_DISPLAY, spp=16,
        progress=True) -> Result:
    """Mesh (unless given a mesh), solve, reconstruct and render ``scene`` through its camera.

    Parameters
    ----------
    mesh : str or MeshResult
        A mesher's name (built here with ``mesher_options``), or a mesh built before (for
        several solves of one mesh; its build time still counts in ``time_s.total``).
    options : SolveOptions, optional
    display : str
        One of :data:`radiosity.display.reconstruct.DISPLAYS`.
    spp : int
        Samples per pixel of the display render (antialiasing).

    Returns
    -------
    Result
        ``stats`` is the content of ``stats.json``.
    """
    check_lit(scene)  # before the mesh
    meter = MemoryMeter()
    t0 = time.perf_counter()
    reused = not isinstance(mesh, str)
    if not reused:
        mesh = build_mesh(scene, mesh, **(mesher_options or {}))
    elif mesher_options:
        raise ValueError("mesher_options are for a mesher's name, not for a mesh built before")
    sol = solve(scene, mesh, options or SolveOptions(), progress=progress)
    t1 = time.perf_counter()
    recon = reconstruct(sol, display)
    t2 = time.perf_counter()
    img, nonfinite = render_reconstruction(scene, recon, spp=spp, seed=sol.options.seed, variant=sol.options.variant)
    t3 = time.perf_counter()
    times = Timings(mesh=mesh.stats.time_s, refine=sol.stats.refine_s, solve=sol.stats.solve_s,
                    reconstruct=t2 - t1, render=t3 - t2,
                    total=(t3 - t0) + (mesh.stats.time_s if reused else 0.0))
    stats = RunStats(scene=scene.name, scene_hash=scene.digest, mesh=mesh.stats, solve=sol.stats,
                     display=DisplayStats(display=display, spp=spp, nonfinite_pixels=nonfinite,
                                          exact_direct=recon.exact_direct, points=recon.points),
                     time_s=times, memory=meter.stats())
    return Result(sol, recon, img, stats)


def write(result: Result, out_dir, *, overwrite=False):
    """Write ``image.exr``, ``image.png``, ``mesh.ply`` and ``stats.json`` into ``out_dir``.

    The folder is written whole (:func:`radiosity.io.files.atomic_dir`): into a temporary folder beside it,
    renamed onto ``out_dir`` when every file is written (an older run there is replaced), so it never
    mixes two runs. A folder holding files this project did not write is refused unless ``overwrite``;
    those files are never removed.
    """
    with atomic_dir(out_dir, overwrite=overwrite, command="solve") as tmp:
        _write_files(result, Path(tmp))
    return Path(out_dir)


def _write_files(result, out):
    scene = result.solution.scene
    rec = result.reconstruction
    write_exr(out / "image.exr", result.image, header={"scene": scene.name, "scene_hash": scene.digest})
    write_png(out / "image.png", tonemap(result.image))
    col = tonemap(rec.values / math.pi)
    if rec.per_vertex:
        write_ply(out / "mesh.ply", rec.vertices, rec.faces, colors=col)
    else:
        write_ply(out / "mesh.ply", rec.vertices, rec.faces, face_colors=col)
    write_json(out / "stats.json", result.stats.to_json())


def summary(stats: RunStats) -> str:
    """A one-screen summary of a solve."""
    t, sv, e = stats.time_s, stats.solve, stats.solve.energy
    lines = [
        f"scene     {stats.scene}  (hash {stats.scene_hash})",
        f"mesher    {stats.mesh.mesher}  display {stats.display.display}",
        f"elements  {sv.elements}   links {sv.links}   rays {sv.rays}",
        f"solve     {sv.iterations} Jacobi iterations over {len(sv.rounds)} rounds, residual {sv.residual:.2e}",
        f"energy    emitted {max(e.emitted):.4g}, escaped fraction "
        f"{', '.join(f'{x:.3f}' for x in e.escaped_fraction)} (R, G, B)",
        f"time      mesh {t.mesh:.2f} s, refine {t.refine:.2f} s, solve {t.solve:.2f} s, "
        f"reconstruct {t.reconstruct:.2f} s, render {t.render:.2f} s, total {t.total:.2f} s",
        f"memory    peak {stats.memory.run_peak_rss_mb:.0f} MB during the run "
        f"(+{stats.memory.run_increase_mb:.0f} MB over its start)",
        "surfaces  (area-weighted radiosity B, R G B)",
    ]
    x = stats.display.exact_direct
    if x is not None:
        lines.insert(-1, f"direct    exact at {x.points} points in {x.time_s:.2f} s; displayed values "
                         f"change by {100 * x.vertex_change:.2f} % (sum of |change| over sum of values)")
    for name, s in sv.surfaces.items():
        b = s.radiosity
        lines.append(f"  {name:24s} {s.elements:6d} elements  B = {b[0]:9.4g} {b[1]:9.4g} {b[2]:9.4g}")
    return "\n".join(lines)
