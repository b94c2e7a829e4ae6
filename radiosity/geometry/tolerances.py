"""Geometric tolerances, in one place.

Every comparison against a small number in the geometry code goes through the
object :data:`tol` defined here, so that the tolerances can be read, documented
and changed together (after trimesh's ``constants.tol``).

Lengths are relative to the size of the object being tested (a polygon's
diameter, a scene's bounding-box diagonal) unless the name says ``abs``.

``tol.strict`` switches on expensive invariant checks (children covering their
parent, umbra inside penumbra, triangulations covering their polygon). The test
suite turns it on; it can also be turned on with the environment variable
``RADIOSITY_STRICT=1``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass
class Tolerances:
    #: A polygon is planar when every vertex lies within this fraction of the
    #: polygon's diameter from its Newell plane.
    planarity: float = 1e-5
    #: A polygon whose area is below this fraction of its squared diameter is
    #: degenerate (zero or near-zero area).
    area: float = 1e-8
    #: Two vertices closer than this fraction of a polygon's diameter are one.
    merge: float = 1e-9
    #: Distance, as a fraction of the scene diagonal, by which shadow rays start
    #: and end off their surfaces (FACTS: 1e-6 .. 1e-4 of the scene scale works).
    ray_offset: float = 2e-5
    #: Relative tolerance on areas when checking that children cover a parent (polygon
    #: algebra snaps to a grid of ~2e-9 of the receiver's size, so meshes built from shadow
    #: polygons match their surfaces to about 1e-7).
    area_sum: float = 1e-6
    #: Cosine below which two planes are considered not to face each other.
    facing: float = 1e-9
    #: A vertex within this fraction of a surface's size (times the cut's length) of a cutting
    #: line lies on it: no cut is made next to a vertex (the split meshers).
    split_snap: float = 1e-6
    #: Constraint vertices closer than this fraction of a surface's size are one in a constrained
    #: Delaunay triangulation (near-duplicates make quality refinement insert points without end).
    pslg_snap: float = 1e-5
    #: Constraint pieces shorter than this fraction of the surface's size are left out of a
    #: triangulation (its snapping merges their end points anyway).
    pslg_min: float = 1e-5
    #: Critical-surface geometry: heights and lengths below this fraction of the scene diagonal
    #: are zero (chords are shortened by it at both ends); features of several surfaces closer
    #: than it are one.
    feature: float = 1e-8
    #: Kept parts of a discontinuity segment shorter than this fraction of the scene diagonal are
    #: dropped (the gaps between the chords of a solid's faces leave such crumbs).
    segment_min: float = 1e-6
    #: An edge of another surface within this fraction of the scene diagonal of a surface's plane
    #: lies on it (a contact line).
    contact: float = 1e-6
    #: Direct lighting at a display vertex is evaluated this fraction of the scene diagonal into
    #: the elements around it (the two sides of a contact line see different things).
    inset: float = 1e-6
    #: Visible parts of an emitter smaller than this fraction of its area are dropped (slivers left
    #: between the projections of pieces that share an edge, at the polygon algebra's grid size).
    sliver_area: float = 1e-7
    #: Display mesh corners closer than this fraction of their surface's size are one vertex.
    display_merge: float = 1e-7
    #: Shadow rays are traced in float32: a scene's offset off its surfaces (``ray_offset`` times
    #: the diagonal) must span at least this many float32 steps at its largest coordinate.
    float32_ulps: float = 4.0
    #: Smallest and largest scene diagonal and coordinate magnitude (absolute): their squares stay
    #: inside float32's normal range with a factor 1e8 to spare.
    size_abs_min: float = 1e-15
    size_abs_max: float = 1.8e15
    #: Two coplanar surfaces facing the same way overlap when their common part exceeds this
    #: fraction of the smaller one's area.
    area_overlap: float = 1e-6
    #: A 2D union (manifold3d's CrossSection) returns its input's vertices rounded to about 1e-8 of
    #: the extent: its vertices within this fraction of the extent are snapped back to the input's.
    union_snap: float = 1e-7
    #: Expensive invariant checks.
    strict: bool = os.environ.get("RADIOSITY_STRICT", "") not in ("", "0")


tol = Tolerances()
