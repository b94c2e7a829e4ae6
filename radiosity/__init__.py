"""Discontinuity-meshed hierarchical radiosity, measured against path-traced ground truth.

The stages are subpackages, in the order the data flows (see docs/architecture.md):
:mod:`radiosity.scene` -> :mod:`radiosity.meshers` -> :mod:`radiosity.solver` ->
:mod:`radiosity.display` -> :mod:`radiosity.comparisons`, over :mod:`radiosity.geometry` and
:mod:`radiosity.visibility`, with :mod:`radiosity.io` and :mod:`radiosity.runtime` at the edges;
:mod:`radiosity.pipeline` runs them in order. Importing this package imports nothing heavy
(Mitsuba is loaded on first use, after :mod:`radiosity.runtime.backend` has chosen a libLLVM).
"""
