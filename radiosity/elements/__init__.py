"""Elements: the hierarchy of convex polygons that the meshers build and the solver refines, and
the form factors between elements and from points to them.

The meshers' output and the solver's input is this one data structure, so it belongs to neither.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.hierarchy`          the element hierarchy, stored as arrays (:class:`Hierarchy`)
:mod:`.formfactor`         form factors: point to polygon, element to element, quadrature
=========================  ================================================================
"""
