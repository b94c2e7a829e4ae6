"""SIGINT and SIGTERM as an exception, :class:`Interrupted`, raised by the command line's handler
(:func:`radiosity.cli.main`) wherever the main thread is, except inside :func:`native` sections
and imports: there the signal is held, and raised when the section ends or, after an import, at
the first check (every :data:`RETRY_S`) that finds the main thread outside every import.

A Python exception raised while Mitsuba or Dr.Jit is inside a call that runs Python code of its
own cannot cross their C++ frames (the process aborts), so their long calls run as native
sections: an interruption then waits for the call (a render pass, a scene's construction). The
first import of an extension module runs Python code from inside C++ too (Mitsuba's builds its
enums), and the libraries are imported where they are first needed, so a signal that arrives in
an import waits for it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

#: seconds between the checks for the end of the imports a held signal waits for
RETRY_S = 0.05


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived."""


_depth = [0]
_held = []  # the signals received and not yet settled
_alarm = []  # the SIGALRM handler before the checks'


#: code that must not take an exception: imports (an extension's init runs Python code from C++),
#: and numba's compiler (llvmlite calls back into Python from C, and drops or mishandles an
#: exception raised there)
_UNSAFE = ("<frozen importlib", f"{os.sep}numba{os.sep}", f"{os.sep}llvmlite{os.sep}")


def _in_import(frame):
    """Whether the stack from ``frame`` down runs an import or numba's compiler (:data:`_UNSAFE`)."""
    while frame is not None:
        name = frame.f_code.co_filename
        if name.startswith(_UNSAFE[0]) or any(s in name for s in _UNSAFE[1:]):
            return True
        frame = frame.f_back
    return False


def deliver(name, frame=None):
    """Raise :class:`Interrupted` for signal ``name`` now, or at the end of the native section, or
    (``frame``, the handler's, inside an import) once the imports are over.

    The signal stays pending until :func:`settle`: a check every :data:`RETRY_S` raises it again
    where the first raise was swallowed (a callback from C, as llvmlite's during a compilation,
    prints and drops an exception) and no :class:`Interrupted` is on its way."""
    _held.append(name)
    if _depth[0]:
        return
    _check_later()
    if not _in_import(frame):
        raise Interrupted(name)


def _check_later():
    if not _alarm:
        _alarm.append(signal.signal(signal.SIGALRM, _check))
    signal.setitimer(signal.ITIMER_REAL, RETRY_S)


def _check(signum, frame):
    """SIGALRM: raise the pending signal unless a native section (its end raises it) or an import
    still runs, or an :class:`Interrupted` is being handled (unwinding towards the command line)."""
    if not _held or _depth[0]:
        return
    _check_later()
    if _in_import(frame) or isinstance(sys.exc_info()[1], Interrupted):
        return
    raise Interrupted(_held[-1])


def quiet_unraisable(previous):
    """A ``sys.unraisablehook`` that drops an :class:`Interrupted` swallowed by a callback from C (the
    pending signal is raised again by the next check) and passes anything else to ``previous``."""

    def hook(unraisable):
        if not isinstance(unraisable.exc_value, Interrupted):
            previous(unraisable)

    return hook


def settle():
    """The pending signal has been handled (the command line has stopped the run): no more checks."""
    signal.setitimer(signal.ITIMER_REAL, 0)
    _held.clear()
    if _alarm:
        signal.signal(signal.SIGALRM, _alarm.pop())


@contextlib.contextmanager
def native():
    """A section in which a signal is held until it ends (then raised)."""
    _depth[0] += 1
    try:
        yield
    finally:
        _depth[0] -= 1
        if not _depth[0] and _held:
            _check_later()
            raise Interrupted(_held[-1])
