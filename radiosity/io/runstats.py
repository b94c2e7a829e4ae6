"""Statistics of a run as small typed records, each written out by one ``to_json()``.

``stats.json`` of ``radiosity solve`` is :class:`RunStats`: the mesh (:class:`MeshStats`),
the solve (:class:`SolveStats`), the reconstruction and render (:class:`DisplayStats`),
times per phase and the memory used (:class:`MemoryStats`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from radiosity.io.files import jsonable


class Record:
    """A dataclass whose ``to_json()`` gives its fields as JSON types (nested records too)."""

    def to_json(self) -> dict:
        return {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass
class MeshStats(Record):
    """What a mesher built (the ``mesh`` section of ``stats.json``)."""

    mesher: str
    options: dict  #: every option, defaults filled in
    roots: int  #: roots of the element hierarchy
    time_s: float  #: time to build the mesh
    #: :func:`radiosity.meshers.quality.mesh_quality` of the mesh's leaves
    quality: dict = field(default_factory=dict)
    #: the mesher's own figures (``segments`` of ``exact-dm``, ``elements_per_region`` of
    #: ``approx-dm``, ...); written beside the common entries
    details: dict = field(default_factory=dict)

    def to_json(self):
        out = super().to_json()
        out.update(jsonable(out.pop("details")))
        return out


@dataclass
class RoundStats(Record):
    """One solve of the refine -> solve rounds."""

    elements: int
    links: int  #: directed (two per stored pair)
    iterations: int
    residual: float
    #: links that failed the re-test after this solve and were refined (None after the last)
    links_refined_after: int | None = None
    leaf_gather: bool = False


@dataclass
class EnergyStats(Record):
    """Energy balance over the leaves, per channel (radiosity units times area)."""

    emitted: list
    captured_by_initial_links: float | None
    absorbed: list
    escaped_fraction: list


@dataclass
class VisibilityStats(Record):
    rays: int
    seconds: float  #: time in the visibility calls (conversion, tracing not hidden, waiting)
    batches: int
    rays_per_s: float
    kernel_compile_s: float


@dataclass
class SurfaceStats(Record):
    area: float
    elements: int
    radiosity: list  #: area-weighted mean B (RGB); an emitter of radiance L has B = pi L


@dataclass
class SolveStats(Record):
    """What the hierarchical solver did (the ``solve`` section of ``stats.json``)."""

    options: dict  #: the :class:`radiosity.solver.options.SolveOptions`
    elements: int  #: leaves
    nodes: int
    links: int  #: directed (two per stored pair)
    initial_links: int
    rays: int
    iterations: int
    residual: float
    rounds: list  #: of RoundStats
    energy: EnergyStats
    visibility: VisibilityStats
    refine_s: float
    solve_s: float
    surfaces: dict  #: surface name -> SurfaceStats
    #: directed cluster links (two per stored pair; 0 without clustering, :mod:`radiosity.solver.clusters`)
    cluster_links: int = 0
    #: clusters in the tree (0 without clustering)
    clusters: int = 0
    #: bytes held by the element and cluster links' stored columns and the cluster links' gather
    link_bytes: int = 0
    #: why the last solve gathered through the push instead of at each leaf (``leaf_gather`` asked
    #: for it), or None
    leaf_gather_skipped: str = None


@dataclass
class ExactDirectStats(Record):
    """Exact direct lighting at the display's points (:func:`radiosity.visibility.backprojection.direct_irradiance`)."""

    points: int
    time_s: float
    #: sum over the displayed values of |exact - plain| over the sum of the plain display's values
    vertex_change: float


@dataclass
class PointStats(Record):
    """Radiosity evaluated at the display's points (:mod:`radiosity.solver.points`)."""

    points: int
    time_s: float


@dataclass
class DisplayStats(Record):
    display: str
    spp: int
    #: pixels with no finite render pass (shown black)
    nonfinite_pixels: int = 0
    exact_direct: ExactDirectStats | None = None
    points: PointStats | None = None


@dataclass
class Timings(Record):
    """Seconds per phase; ``total`` counts the mesh's build time even when the mesh was reused."""

    mesh: float = 0.0
    refine: float = 0.0
    solve: float = 0.0
    reconstruct: float = 0.0
    render: float = 0.0
    total: float = 0.0


@dataclass
class MemoryStats(Record):
    """Memory of the process over one run (Linux: the peak is reset when the run starts)."""

    #: the process's peak resident set size during the run, MB
    run_peak_rss_mb: float
    #: its resident set size when the run started, MB
    start_rss_mb: float

    @property
    def run_increase_mb(self):
        """How far the run's peak rose above the size it started from."""
        return self.run_peak_rss_mb - self.start_rss_mb

    def to_json(self):
        return dict(super().to_json(), run_increase_mb=self.run_increase_mb)


@dataclass
class RunStats(Record):
    """``stats.json`` of a solve: scene, mesh, solve, display, times and memory."""

    scene: str
    scene_hash: str
    mesh: MeshStats
    solve: SolveStats
    display: DisplayStats
    time_s: Timings
    memory: MemoryStats

    @property
    def elements(self):
        return self.solve.elements

    @property
    def links(self):
        return self.solve.links


# ----------------------------------------------------------------------------
# Memory of this process
# ----------------------------------------------------------------------------

def _status_mb(key):
    """A size (MB) from ``/proc/self/status`` (``VmRSS``, ``VmHWM``), None where there is none."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def current_rss_mb():
    """The process's resident set size now, MB (NaN where it cannot be read)."""
    v = _status_mb("VmRSS")
    return math.nan if v is None else v


def _peak_rss_mb():
    v = _status_mb("VmHWM")
    if v is None:
        import resource

        v = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return v


class MemoryMeter:
    """Measure a run's peak memory: ``m = MemoryMeter()`` at its start, ``m.stats()`` at its end.

    On Linux the kernel's peak (``VmHWM``) is reset to the current size at the start, so the
    peak is the run's own; elsewhere it is the process's peak since it started.
    """

    def __init__(self):
        try:
            with open("/proc/self/clear_refs", "w") as f:
                f.write("5")
        except OSError:
            pass
        self.start = current_rss_mb()

    def stats(self) -> MemoryStats:
        return MemoryStats(run_peak_rss_mb=_peak_rss_mb(), start_rss_mb=self.start)
