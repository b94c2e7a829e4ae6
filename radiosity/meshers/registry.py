"""The mesher registry: every initial mesh and hierarchy the solver can start from.

A mesher is a function ``mesher(scene, **options) -> MeshResult`` registered under a name
with :func:`register`, together with its options (:class:`radiosity.options.Option`). It
decides the roots of the element hierarchy (and may build trees under them); the
hierarchical solver then refines the leaves further where its oracle asks.
``radiosity solve --mesher NAME`` and the comparison harness select meshers by name.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from radiosity.elements.hierarchy import Hierarchy
from radiosity.io.runstats import MeshStats
from radiosity.meshers.quality import mesh_quality
from radiosity.options import Option, OptionError, check_all


@dataclass
class MeshResult:
    """An initial mesh: the element hierarchy a mesher built and its statistics.

    The solver refines a copy of :attr:`hierarchy`, so one mesh serves any number of solves.
    """

    hierarchy: Hierarchy
    stats: MeshStats
    #: discontinuity segments per surface index: ``((k, 2) a, (k, 2) b, (k,) degree)`` in the
    #: surface's frame (``exact-dm``); None when the mesher records none
    segments: dict | None = None
    #: the segments left out as not worth their elements (``exact-dm``'s ``cull``), the same form
    culled: dict | None = None


@dataclass(frozen=True)
class Mesher:
    name: str
    func: object
    options: tuple  #: of Option
    help: str

    def option(self, name):
        for o in self.options:
            if o.name == name:
                return o
        raise OptionError(f"mesher {self.name!r}", name,
                          f"is not an option of this mesher (it takes: {', '.join(self.option_names) or 'none'})")

    @property
    def option_names(self):
        return sorted(o.name for o in self.options)


MESHERS: dict[str, Mesher] = {}
#: the mesher of ``radiosity solve`` and :func:`radiosity.pipeline.run` unless told otherwise: the
#: full discontinuity mesh (the best penumbrae per element, and contact lines as edges)
DEFAULT_MESHER = "exact-dm"


def register(name, help, options=()):
    """Decorator registering ``func(scene, **options)`` as mesher ``name``.

    ``func`` returns ``(hierarchy, details)``, ``(hierarchy, details, segments)`` or
    ``(hierarchy, details, segments, culled)``: the :class:`~radiosity.elements.hierarchy.Hierarchy` it
    built, a dict of its own figures (the ``details`` of :class:`~radiosity.io.runstats.MeshStats`) and
    optionally the discontinuity segments of :attr:`MeshResult.segments` and those it left out
    (:attr:`MeshResult.culled`). ``options`` are :class:`~radiosity.options.Option`
    objects; :func:`build_mesh` checks every value against them before calling ``func``.
    """
    options = tuple(options)
    for o in options:
        if not isinstance(o, Option):
            raise TypeError(f"mesher {name!r}: options must be Option objects, got {o!r}")

    def deco(func):
        if name in MESHERS:
            raise ValueError(f"mesher {name!r} registered twice")
        MESHERS[name] = Mesher(name, func, options, help)
        return func
    return deco


def mesher_names():
    return sorted(MESHERS)


def get_mesher(name) -> Mesher:
    """The registered mesher ``name``; an unknown name is a :class:`KeyError` listing the known."""
    if name not in MESHERS:
        raise KeyError(f"unknown mesher {name!r} (available: {', '.join(mesher_names())})")
    return MESHERS[name]


def mesher_options(name, options, where=None):
    """Every option of mesher ``name`` with ``options`` checked and defaults filled in.

    Raises
    ------
    KeyError
        For an unknown mesher.
    OptionError
        For an unknown option or a bad value (naming ``where``, default the mesher).
    """
    m = get_mesher(name)
    return check_all(m.options, dict(options or {}), where or f"mesher {name!r}", kind=f"option of mesher {name!r}")


def build_mesh(scene, name="uniform", **options) -> MeshResult:
    """Run mesher ``name`` with its options (checked first; unknown options are an error)."""
    m = get_mesher(name)
    opts = mesher_options(name, options)
    t0 = time.perf_counter()
    out = m.func(scene, **opts)
    hierarchy, details, *rest = out
    segments = rest[0] if rest else None
    culled = rest[1] if len(rest) > 1 else None
    t = time.perf_counter() - t0
    stats = MeshStats(mesher=name, options=opts, roots=int(len(hierarchy.roots)), time_s=t,
                      quality=mesh_quality(hierarchy), details=dict(details))
    return MeshResult(hierarchy, stats, segments, culled)
