"""Hierarchical radiosity: links, refinement, clusters and the gathers, over the elements of
:mod:`radiosity.elements`.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.hierarchical`       :func:`solve` and :class:`Solution`: refinement and solves
:mod:`.options`            :class:`SolveOptions`, the solver's settings
:mod:`.links`              facing pairs, the initial links, the last gather's pair count
:mod:`.clusters`           volume clustering (cluster links, evaluated on the fly)
:mod:`.gather`             the last gather's kernels: sources pushed down, moments, visibility
:mod:`.source_shapes`      the direct light's variation over near leaf sources
:mod:`.points`             the solution's radiosity at points (point collocation)
:mod:`.linksplit`          links split between fits over nodes and pairs at the leaves
:mod:`.interpolation`      leaves subdivided where a quadratic misses their point values
=========================  ================================================================
"""


#: the package's public names, each imported from its module on first use (so that importing one
#: module of the package does not import the others)
_EXPORTS = {
    "Solution": "radiosity.solver.hierarchical",
    "SolveOptions": "radiosity.solver.options",
    "solve": "radiosity.solver.hierarchical",
}


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_EXPORTS[name]), name)


__all__ = sorted(_EXPORTS)
