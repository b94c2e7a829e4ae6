"""The process around the work: Mitsuba's set-up, interrupts, progress and resource limits.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.backend`            Mitsuba and Dr.Jit set up safely (libLLVM), library versions
:mod:`.interrupts`         SIGINT and SIGTERM as an exception, native sections
:mod:`.progress`           a small progress display on standard error
:mod:`.resources`          memory and Mitsuba limits, said before the work
=========================  ================================================================
"""
