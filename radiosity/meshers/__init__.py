"""The meshers: every initial mesh the solver can start from, selected by name.

=====================  =====================================================================
module                 meshers
=====================  =====================================================================
:mod:`.uniform`        ``uniform``
:mod:`.seed_split`     ``seed-split``, ``seed-split-umbra``, ``seed-split-penumbra``
:mod:`.approx_dm`      ``approx-dm``, ``approx-dm-quality``
:mod:`.exact_dm`       ``exact-dm``
=====================  =====================================================================

:mod:`.registry` holds the registry and :func:`build_mesh`; :mod:`.tree` the per-surface
element trees; :mod:`.cdt` the constrained Delaunay triangulation; :mod:`.quality` the mesh
quality measures. A new mesher is a module that registers itself with :func:`register`,
imported below.
"""

# the meshers register themselves when imported
from radiosity.meshers import approx_dm, exact_dm, seed_split, uniform  # noqa: E402, F401, I001
from radiosity.meshers.registry import (DEFAULT_MESHER, MESHERS, Mesher, MeshResult, build_mesh, get_mesher,
                                       mesher_names,
                       mesher_options, register)

__all__ = ["DEFAULT_MESHER", "MESHERS", "MeshResult", "Mesher", "build_mesh", "get_mesher", "mesher_names",
           "mesher_options", "register"]
