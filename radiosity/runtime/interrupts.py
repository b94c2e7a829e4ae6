"""SIGINT and SIGTERM as an exception, :class:`Interrupted`, raised by the command line's handler
(:func:`radiosity.cli.main`) wherever the main thread is, except inside :func:`native` sections:
there the signal is held and raised when the section ends.

A Python exception raised while Mitsuba or Dr.Jit is inside a call that runs Python code of its
own cannot cross their C++ frames (the process aborts), so their long calls run as native
sections: an interruption then waits for the call (a render pass, a scene's construction).
"""

from __future__ import annotations

import contextlib


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived."""


_depth = [0]
_held = []


def deliver(name):
    """Raise :class:`Interrupted` for signal ``name`` now, or at the end of the native section."""
    if _depth[0]:
        _held.append(name)
        return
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
            name = _held[-1]
            _held.clear()
            raise Interrupted(name)
