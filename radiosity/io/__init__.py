"""Files in and out at the edges, written atomically, and the statistics of a run.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.files`              output folders, JSON, EXR, PNG and PLY
:mod:`.runstats`           a run's statistics as typed records (``stats.json``)
=========================  ================================================================
"""
