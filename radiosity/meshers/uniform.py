"""``uniform``: each surface's convex pieces are the roots; the solver subdivides them."""

from __future__ import annotations

from radiosity.meshers.registry import register
from radiosity.meshers.tree import roots_from_surfaces


@register("uniform", "each surface's convex pieces are roots; the solver subdivides them 4 ways at edge midpoints")
def uniform(scene):
    h = roots_from_surfaces(scene, [s.convex_pieces() for s in scene.surfaces])
    return h, {}
