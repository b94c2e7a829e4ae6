"""Test configuration: strict invariant checks on, progress displays off, shared fixtures."""

import functools
import os

import pytest

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.tolerances import tol  # noqa: E402

tol.strict = True

from hypothesis import settings  # noqa: E402

# property-based tests draw the same examples every run (results are deterministic)
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")


@functools.lru_cache(maxsize=None)
def _load(name):
    from radiosity.scene import load_scene

    return load_scene(name)


@pytest.fixture(scope="session")
def scene():
    """``scene(name)``: a built-in scene, loaded once per test session (do not modify it)."""
    return _load


@pytest.fixture(scope="session")
def mesh():
    """``mesh(scene, mesher, **options)``: :func:`radiosity.meshers.build_mesh`, built once per
    session for each scene, mesher and options (the solver never modifies a mesh)."""
    from radiosity.meshers import build_mesh

    cache = {}

    def get(s, mesher="uniform", **options):
        key = (s.name, s.digest, mesher, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = build_mesh(s, mesher, **options)
        return cache[key]
    return get


@pytest.fixture(scope="session")
def cornell(scene):
    """The Cornell box solved and rendered at default settings: ``(scene, Result, Reference, labels)``."""
    from radiosity.pipeline import run
    from radiosity.references.render import load_reference
    from radiosity.render import surface_labels

    s = scene("cornell-box")
    return s, run(s, progress=False), load_reference(s), surface_labels(s)
