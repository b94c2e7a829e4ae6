"""Shadow rays, batched through Mitsuba's ``scene.ray_test`` (Embree on the CPU).

Rays start and end a small offset off their surfaces, along each surface's
front normal (FACTS: with no offset most rays between two surfaces report a
false self-hit).
"""

from __future__ import annotations

import time

import numpy as np

from . import backend
from .mitsuba_scene import geometry_scene
from .tolerances import tol

BATCH = 1 << 22


class Visibility:
    """Occlusion queries against the scene's polygons.

    Attributes
    ----------
    rays : int
        Rays traced so far.
    seconds : float
        Time spent in :meth:`occluded` (conversion and tracing).
    """

    def __init__(self, scene, variant=None):
        self.mi = backend.mitsuba(variant)
        if not (self.mi.variant().startswith("llvm") or self.mi.variant().startswith("cuda")):
            raise backend.BackendError(f"batched shadow rays need an llvm_* or cuda_* Mitsuba variant, "
                                       f"not {self.mi.variant()!r}")
        self.mscene = geometry_scene(self.mi, scene)
        self.offset = tol.ray_offset * scene.diagonal
        self.rays = 0
        self.seconds = 0.0

    def occluded(self, origins, targets):
        """Whether the segment from each origin to its target is blocked.

        Parameters
        ----------
        origins, targets : (n, 3) float
            Already offset off their surfaces.

        Returns
        -------
        (n,) bool
        """
        import drjit as dr

        mi = self.mi
        t0 = time.perf_counter()
        n = len(origins)
        out = np.empty(n, dtype=bool)
        for s in range(0, n, BATCH):
            o = np.ascontiguousarray(origins[s:s + BATCH], dtype=np.float64)
            d = np.asarray(targets[s:s + BATCH], dtype=np.float64) - o
            dist = np.linalg.norm(d, axis=1)
            d = d / np.where(dist > 0, dist, 1.0)[:, None]
            ray = mi.Ray3f(mi.Point3f(o.T.astype(np.float32)), mi.Vector3f(d.T.astype(np.float32)))
            ray.maxt = mi.Float(dist.astype(np.float32))
            hit = self.mscene.ray_test(ray)
            out[s:s + BATCH] = np.array(hit, dtype=bool)
            dr.sync_thread()
        self.rays += n
        self.seconds += time.perf_counter() - t0
        return out

    def raw_throughput(self, n, seed=0):
        """Rays per second of ``ray_test`` alone on ``n`` random rays inside the scene's box (one batch)."""
        import drjit as dr

        mi = self.mi
        bb = self.mscene.bbox()
        lo = np.array([bb.min.x, bb.min.y, bb.min.z], dtype=np.float32)
        hi = np.array([bb.max.x, bb.max.y, bb.max.z], dtype=np.float32)
        rng = np.random.default_rng(seed)
        o = rng.uniform(lo, hi, (n, 3)).astype(np.float32)
        t = rng.uniform(lo, hi, (n, 3)).astype(np.float32)
        d = t - o
        dist = np.linalg.norm(d, axis=1)
        d /= dist[:, None]
        t0 = time.perf_counter()
        ray = mi.Ray3f(mi.Point3f(o.T), mi.Vector3f(d.T))
        ray.maxt = mi.Float(dist)
        hit = np.array(self.mscene.ray_test(ray), dtype=bool)
        dr.sync_thread()
        return n / (time.perf_counter() - t0), float(hit.mean())
