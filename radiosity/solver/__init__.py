"""Hierarchical radiosity: links, refinement, clusters and the gathers, over the elements of
:mod:`radiosity.elements`.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.hierarchical`       :func:`solve` and :class:`Solution`: refinement and solves
:mod:`.options`            :class:`SolveOptions`, the solver's settings
:mod:`.state`              :class:`SolverState`: what the stages of a solve share (links, ``B``, threshold)
:mod:`.links`              facing pairs, the initial links, the last gather's pair count
:mod:`.clusters`           volume clustering (cluster links, evaluated on the fly)
:mod:`.gather`             the last gather's kernels: sources pushed down, moments, visibility
:mod:`.source_shapes`      the direct light's variation over near leaf sources
:mod:`.points`             the solution's radiosity at points (point collocation)
:mod:`.linksplit`          links split between fits over nodes and pairs at the leaves
:mod:`.interpolation`      leaves subdivided where a quadratic misses their point values
=========================  ================================================================
"""


from radiosity.runtime.lazy import lazy_exports

#: the package's public names, each imported from its module on first use
__getattr__, __all__ = lazy_exports(__name__, {
    "Solution": "radiosity.solver.hierarchical",
    "SolveOptions": "radiosity.solver.options",
    "SolverState": "radiosity.solver.state",
    "solve": "radiosity.solver.hierarchical",
})
