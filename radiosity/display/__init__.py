"""A solution made visible: reconstruction, the image through the scene camera, and mesh drawings.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.reconstruct`        the display registry and the displays (constant, Gouraud, quadratic)
:mod:`.image`              a reconstruction rendered through the scene camera; pixel labels
:mod:`.drawing`            figures of a surface's initial mesh
=========================  ================================================================
"""
