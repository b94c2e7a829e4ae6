"""What hides what: shadow rays, shadow polygons, discontinuity segments and exact direct light.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.rays`               shadow rays batched through Mitsuba (:class:`Visibility`)
:mod:`.shadows`            umbra and penumbra polygons per emitter and receiver
:mod:`.discontinuities`    the critical segments of every emitter on every surface
:mod:`.significance`       the visible change a discontinuity line makes
:mod:`.backprojection`     exact direct irradiance at points, by backprojection
=========================  ================================================================
"""
