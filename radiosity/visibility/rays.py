"""Shadow rays, batched through Mitsuba's ``scene.ray_test`` (Embree on the CPU).

Rays start and end a small offset off their surfaces, along each surface's
front normal (FACTS: with no offset most rays between two surfaces report a
false self-hit).
"""

from __future__ import annotations

import time

import numpy as np

from radiosity.geometry.tolerances import tol
from radiosity.runtime import backend
from radiosity.runtime.interrupts import native
from radiosity.scene.mitsuba_scene import geometry_scene

BATCH = 1 << 17
#: Dr.Jit compiles the ray_test kernel once per array size (the size is part of the kernel), so
#: rays go in batches of a few sizes, all compiled up front: the powers of two up to BATCH
SIZES = tuple(1 << k for k in range(8, 18))
#: a batch's tail is padded up to the next size when that adds at most this many rays, else it
#: is cut into batches of smaller sizes (a call costs about as much as tracing this many rays)
PAD = 2048


class Pending:
    """Rays being traced: ``n`` rays in pieces of ``(k, Dr.Jit mask)``."""

    def __init__(self, n, pieces):
        self.n, self.pieces = n, pieces


class Visibility:
    """Occlusion queries against the scene's polygons.

    Attributes
    ----------
    rays : int
        Rays traced so far.
    seconds : float
        Time spent in :meth:`launch` and :meth:`collect` (conversion, tracing, waiting).
    batches : int
        Calls of :meth:`occluded` (or :meth:`launch`).
    compile_seconds : float
        The one-time kernel compilation of the first ``ray_test``.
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
        self.batches = 0
        import drjit as dr

        # rows of a flat float64 array gathered as points; one index array per batch size
        self._point64 = dr.llvm.ad.Array3f64 if self.mi.variant().startswith("llvm") else dr.cuda.ad.Array3f64
        self._index = {}
        with native():
            for size in SIZES:
                self._index[size] = dr.arange(self.mi.UInt32, size)
                dr.eval(self._index[size])
        # the first ray_test of each batch size compiles its kernel: do it here, timed apart
        t0 = time.perf_counter()
        for size in SIZES:
            self.occluded(np.zeros((size, 3)), np.ones((size, 3)))
        self.compile_seconds = time.perf_counter() - t0
        self.rays = self.batches = 0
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
        return self.collect(self.launch(origins, targets))

    def launch(self, origins, targets):
        """Start tracing (Dr.Jit evaluates asynchronously); :meth:`collect` waits for the answer.

        The caller may compute something else in between: the tracing then runs on Dr.Jit's
        worker threads meanwhile.

        Returns
        -------
        Pending
        """
        import drjit as dr

        mi = self.mi
        t0 = time.perf_counter()
        n = len(origins)
        pieces = []
        s = 0
        while s < n:
            # whole batches of BATCH, then the tail greedily in smaller sizes; the last piece is
            # padded with zero-length rays (which hit nothing) up to the next size
            r = n - s
            up = next((c for c in SIZES if c >= r), BATCH)
            if r >= BATCH:
                size = k = BATCH
            elif up - r <= PAD or r < SIZES[0]:
                size, k = up, r
            else:
                size = k = max(c for c in SIZES if c <= r)
            # the (k, 3) float64 rows go to Dr.Jit as they are (a contiguous copy); gathering
            # the coordinates and rounding them to float32 happen inside the ray_test kernel
            ends, keep = [], []
            for pts in (origins, targets):
                flat = np.ascontiguousarray(pts[s:s + k], dtype=np.float64).reshape(-1)
                if size > k:
                    flat = np.concatenate([flat, np.zeros(3 * (size - k))])
                with native():
                    ends.append(mi.Float64(flat))
                keep.append(flat)
            idx = self._index[size]
            with native():  # a signal waits for the piece (radiosity.runtime.interrupts)
                o, t = (mi.Point3f(dr.gather(self._point64, e, idx)) for e in ends)
                d = t - o
                dist = dr.norm(d)
                ray = mi.Ray3f(o, d / dr.maximum(dist, 1e-30))
                ray.maxt = dist
                hit = self.mscene.ray_test(ray)
                dr.eval(hit)  # one kernel per piece, of a size compiled up front
            pieces.append((k, hit, keep))  # the numpy rows stay alive until collected
            s += k
        self.seconds += time.perf_counter() - t0
        return Pending(n, pieces)

    def backfacing(self, origins, directions):
        """Whether the first surface each ray meets shows it its back, ``(n,) bool`` (a ray that
        meets nothing: False). Rays start at ``origins`` (already offset) along unit
        ``directions``; all rays from inside a closed solid of one-sided polygons see backs."""
        import drjit as dr

        mi = self.mi
        n = len(origins)
        out = np.zeros(n, dtype=bool)
        for s in range(0, n, BATCH):
            o = np.ascontiguousarray(origins[s:s + BATCH], dtype=np.float32)
            d = np.ascontiguousarray(directions[s:s + BATCH], dtype=np.float32)
            with native():
                ray = mi.Ray3f(mi.Point3f(o[:, 0], o[:, 1], o[:, 2]), mi.Vector3f(d[:, 0], d[:, 1], d[:, 2]))
                si = self.mscene.ray_intersect(ray)
                back = si.is_valid() & (dr.dot(si.n, ray.d) > 0)
                out[s:s + BATCH] = np.asarray(back.numpy(), dtype=bool)
        return out

    def collect(self, pending):
        """The answer of :meth:`launch`, ``(n,) bool``."""
        t0 = time.perf_counter()
        out = np.empty(pending.n, dtype=bool)
        s = 0
        for k, hit, _ in pending.pieces:
            with native():
                out[s:s + k] = hit.numpy()[:k]
            s += k
        self.rays += pending.n
        self.batches += 1
        self.seconds += time.perf_counter() - t0
        return out
