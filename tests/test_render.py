"""Rendering through the scene camera: pixel labels, pixel alignment with the reference."""

import math

import numpy as np

from radiosity.render import surface_labels
from radiosity.scene import load_scene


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
    from radiosity.references.render import load_reference
    from radiosity.render import render_solution
    from radiosity.solver import solve

    s = scene("triangle-occluder")
    solution = solve(s, mesh(s), progress=False)
    img = render_solution(solution, "gouraud")
    ref = load_reference(s).image
    lit_ref = ref.sum(-1) > 1e-3
    lit_img = img.sum(-1) > 1e-3
    assert (lit_ref != lit_img).mean() < 0.005
    assert math.isclose(img[lit_img].mean() / ref[lit_img].mean(), 1.0, rel_tol=0.1)
