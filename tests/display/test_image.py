"""Rendering through the scene camera: pixel labels, pixel alignment with the reference."""

import math

import numpy as np

from radiosity.display.image import surface_labels
from radiosity.scene.format import load_scene


def test_surface_labels_see_the_cornell_box():
    """The label image puts the floor at the bottom, the light at the top centre, and marks edge pixels -1."""
    scene = load_scene("cornell-box")
    lab = surface_labels(scene)
    h, w = lab.shape
    assert lab[int(0.96 * h), w // 2] == scene.surface_index("floor")
    ys, xs = np.nonzero(lab == scene.surface_index("light"))
    assert ys.mean() < 0.2 * h and abs(xs.mean() - w / 2) < 0.05 * w
    assert (lab == -1).mean() < 0.25
    # red wall on the image's left (Cornell camera looks along +z, so +x is on the left)
    assert lab[h // 2, w // 10] == scene.surface_index("red_wall")


def test_solution_render_is_pixel_aligned(scene, mesh):
    """Rendering the solution lights exactly the pixels the reference sees (same camera and film)."""
    from radiosity.display.image import render_solution
    from radiosity.references.render import load_reference
    from radiosity.solver.hierarchical import solve

    s = scene("triangle-occluder")
    solution = solve(s, mesh(s), progress=False)
    img = render_solution(solution, "gouraud")
    ref = load_reference(s).image
    lit_ref = ref.sum(-1) > 1e-3
    lit_img = img.sum(-1) > 1e-3
    assert (lit_ref != lit_img).mean() < 0.005
    assert math.isclose(img[lit_img].mean() / ref[lit_img].mean(), 1.0, rel_tol=0.1)


def _square_scene(angle_deg=20.0):
    """A 2 x 2 emissive square of radiance 1, turned by ``angle_deg`` about the view axis, seen
    from 5 units at 40 degrees in 64 x 64 pixels: a scene-like object and its reconstruction."""
    from types import SimpleNamespace

    from radiosity.display.reconstruct import Reconstruction
    from radiosity.scene.model import Camera

    cam = Camera(np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 40.0, (64, 64))
    t = math.radians(angle_deg)
    rot = np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])
    v = np.c_[np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) @ rot, np.zeros(4)]
    rec = Reconstruction(v, np.array([[0, 1, 2], [0, 2, 3]]), np.full((4, 3), math.pi), True, "gouraud")
    return SimpleNamespace(camera=cam), rec


def test_a_shown_solution_estimates_each_pixels_coverage_to_a_few_percent():
    """Pixels an edge crosses: the display's 16 samples per pixel give the covered fraction with an
    RMS error under 0.06 (measured 0.038 to 0.045 over seeds 0 to 2; independent samples give 0.10),
    against a 1,024-sample render; the image's total stays within 0.1 %."""
    from radiosity.display.image import render_reconstruction

    sc, rec = _square_scene()
    cov = render_reconstruction(sc, rec, spp=1024)[0][..., 0]
    edge = (cov > 0.02) & (cov < 0.98)
    assert edge.sum() > 100
    for seed in range(3):
        img, bad = render_reconstruction(sc, rec, spp=16, seed=seed)
        e = img[..., 0] - cov
        assert bad == 0
        assert np.sqrt((e[edge] ** 2).mean()) < 0.06
        assert abs(e.sum()) < 1e-3 * cov.sum()


def test_a_nan_sliver_costs_its_pixels_no_value():
    """A sliver triangle 1/50 of a pixel wide whose value is NaN, inside the square: the pixels it
    crosses are rendered again, and each comes out at the square's radiance (1) from its finite
    passes; a triangle that covers whole pixels with NaN leaves those pixels black and counted."""
    from radiosity.display.image import render_reconstruction
    from radiosity.display.reconstruct import Reconstruction

    sc, rec = _square_scene(0.0)
    px = 2 * 5 * math.tan(math.radians(20)) / 64  # one pixel in scene units at the square
    w = px / 50
    sliver = np.array([[-0.5, -w, 1e-4], [0.5, -w, 1e-4], [0.5, w, 1e-4]])
    v = np.r_[rec.vertices, sliver]
    vals = np.r_[rec.values, np.full((3, 3), np.nan)]
    r2 = Reconstruction(v, np.r_[rec.faces, [[4, 5, 6]]], vals, True, "gouraud")
    img, bad = render_reconstruction(sc, r2, spp=64)
    assert bad == 0 and np.isfinite(img).all()
    inner = img[20:44, 20:44, 0]
    assert np.allclose(inner, 1.0, atol=1e-5)
    big = np.array([[-0.3, -0.3, 1e-4], [0.3, -0.3, 1e-4], [0.3, 0.3, 1e-4]])
    r3 = Reconstruction(np.r_[rec.vertices, big], np.r_[rec.faces, [[4, 5, 6]]], vals, True, "gouraud")
    img, bad = render_reconstruction(sc, r3, spp=64)
    assert bad > 20 and np.isfinite(img).all()
