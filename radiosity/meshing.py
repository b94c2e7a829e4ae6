"""The mesher registry: every initial mesh and hierarchy the solver can start from.

A mesher is a function ``mesher(scene, **options) -> MeshResult`` registered
under a name with :func:`register`. It decides the roots of the element
hierarchy (and may build trees under them); the hierarchical solver then
refines the leaves further where its oracle asks. ``radiosity solve --mesher
NAME`` and the comparison harness select meshers by name.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import geometry as geo
from .hierarchy import Hierarchy


@dataclass
class MeshResult:
    hierarchy: Hierarchy
    #: the ``mesh`` section of ``stats.json`` (mesher-specific entries allowed)
    stats: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Mesher:
    name: str
    func: object
    options: dict  #: option name -> (default, help)
    help: str


MESHERS: dict[str, Mesher] = {}


def register(name, help, options=None):
    """Decorator registering ``func(scene, **options) -> MeshResult`` as mesher ``name``."""
    def deco(func):
        if name in MESHERS:
            raise ValueError(f"mesher {name!r} registered twice")
        MESHERS[name] = Mesher(name, func, dict(options or {}), help)
        return func
    return deco


def mesher_names():
    return sorted(MESHERS)


def build_mesh(scene, name="uniform", **options) -> MeshResult:
    """Run mesher ``name`` with its options (unknown options are an error)."""
    if name not in MESHERS:
        raise KeyError(f"unknown mesher {name!r} (available: {', '.join(mesher_names())})")
    m = MESHERS[name]
    unknown = set(options) - set(m.options)
    if unknown:
        raise KeyError(f"mesher {name!r} has no option(s) {', '.join(sorted(unknown))} "
                       f"(it takes: {', '.join(sorted(m.options)) or 'none'})")
    opts = {k: v[0] for k, v in m.options.items()}
    opts.update(options)
    t0 = time.perf_counter()
    res = m.func(scene, **opts)
    res.stats.setdefault("time_s", time.perf_counter() - t0)
    res.stats.setdefault("mesher", name)
    res.stats.setdefault("options", opts)
    return res


def roots_from_surfaces(scene, polygons_per_surface):
    """A hierarchy whose roots are the given convex polygons.

    Parameters
    ----------
    polygons_per_surface : list (one entry per scene surface) of lists of (k, 3) float
    """
    polys, owner = [], []
    for s, plist in enumerate(polygons_per_surface):
        for p in plist:
            polys.append(p)
            owner.append(s)
    width = max(4, max(len(p) for p in polys))
    verts, _ = geo.pad_polygons(polys, width)
    h = Hierarchy(width=width, capacity=max(1024, 8 * len(polys)))
    h.add(verts, np.array(owner))
    return h


@register("uniform", "each surface's convex pieces are roots; the solver subdivides them 4 ways at edge midpoints")
def uniform(scene):
    h = roots_from_surfaces(scene, [s.convex_pieces() for s in scene.surfaces])
    return MeshResult(h, {"roots": int(h.n)})
