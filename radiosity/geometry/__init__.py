"""Geometry of planar polygons, with no knowledge of radiosity.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.polygons`           contours, areas, frames, convex pieces, sampling (pure numpy)
:mod:`.segment_clip`       segments clipped against half-planes and convex polygons
:mod:`.tolerances`         every geometric tolerance, in one object (:data:`tol`)
:mod:`.bvh`                a bounding-volume hierarchy of surfaces' boxes
:mod:`.shafts`             shaft culling: the surfaces between a receiver and an emitter
:mod:`.contacts`           contact lines: edges of one surface lying on another
=========================  ================================================================
"""
