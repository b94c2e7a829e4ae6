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
import signal

#: seconds between the checks for the end of the imports a held signal waits for
RETRY_S = 0.05


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived."""


_depth = [0]
_held = []


def _in_import(frame):
    """Whether the stack from ``frame`` down runs an import."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def deliver(name, frame=None):
    """Raise :class:`Interrupted` for signal ``name`` now, or at the end of the native section, or
    (``frame``, the handler's, inside an import) once the imports are over."""
    if _depth[0]:
        _held.append(name)
        return
    if _in_import(frame):
        _held.append(name)
        _check_later()
        return
    raise Interrupted(name)


def _check_later():
    signal.signal(signal.SIGALRM, _check)
    signal.setitimer(signal.ITIMER_REAL, RETRY_S)


def _check(signum, frame):
    """SIGALRM: raise the held signal unless a native section (its end raises it) or an import still
    runs."""
    if not _held or _depth[0]:
        return
    if _in_import(frame):
        _check_later()
        return
    _raise_held()


def _raise_held():
    name = _held[-1]
    _held.clear()
    raise Interrupted(name)


@contextlib.contextmanager
def native():
    """A section in which a signal is held until it ends (then raised)."""
    _depth[0] += 1
    try:
        yield
    finally:
        _depth[0] -= 1
        if not _depth[0] and _held:
            _raise_held()
