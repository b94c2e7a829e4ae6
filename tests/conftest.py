"""Test configuration: strict invariant checks on, progress displays off, shared fixtures."""

import functools
import os

import pytest

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.geometry.tolerances import tol  # noqa: E402

tol.strict = True

from hypothesis import settings  # noqa: E402

# property-based tests draw the same examples every run (results are deterministic)
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")


@functools.lru_cache(maxsize=None)
def _load(name):
    from radiosity.scene.format import load_scene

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
    from radiosity.display.image import surface_labels
    from radiosity.pipeline import run
    from radiosity.references.render import load_reference

    s = scene("cornell-box")
    return s, run(s, progress=False), load_reference(s), surface_labels(s)


#: a small room (floor, back wall, a box, a lamp) seen at 24 x 18 pixels: the scene of the command
#: tests that run every command for real (solve, mesh, compare, sweep, reference)
TINY_SCENE = """description = "A floor, a back wall and a box under a lamp, at 24 x 18 pixels."
[camera]
origin = [0.0, 1.0, -3.0]
target = [0.0, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [24, 18]
[materials.w]
reflectance = [0.6, 0.5, 0.4]
[materials.lamp]
reflectance = [0.0, 0.0, 0.0]
radiance = [5.0, 5.0, 5.0]
[[polygon]]
name = "floor"
material = "w"
vertices = [[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]]
[[polygon]]
name = "back"
material = "w"
vertices = [[-1.0, 0.0, 1.0], [-1.0, 1.5, 1.0], [1.0, 1.5, 1.0], [1.0, 0.0, 1.0]]
[[box]]
name = "box"
material = "w"
center = [0.1, 0.2, 0.1]
size = [0.4, 0.4, 0.4]
rotate_y = 20.0
faces = ["top", "left", "right", "front", "back"]
[[polygon]]
name = "lamp"
material = "lamp"
vertices = [[-0.2, 1.4, -0.2], [0.2, 1.4, -0.2], [0.2, 1.4, 0.2], [-0.2, 1.4, 0.2]]
"""


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """``(scene file, reference EXR)``: :data:`TINY_SCENE` and a 64-spp reference of it."""
    from radiosity.references.render import write_reference
    from radiosity.scene.format import load_scene

    d = tmp_path_factory.mktemp("tiny")
    path = d / "tiny.toml"
    path.write_text(TINY_SCENE)
    ref, _ = write_reference(load_scene(path), d / "tiny-reference.exr", spp=64, passes=4, progress=False)
    return path, ref
