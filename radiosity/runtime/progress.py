"""A small progress display on standard error (silent when not a terminal unless forced)."""

from __future__ import annotations

import os
import sys
import time


class Progress:
    """``with Progress("solve", total=n) as p: p.update(k, "note")``."""

    def __init__(self, label, total=None, *, enabled=None, stream=None):
        self.label, self.total = label, total
        self.stream = stream or sys.stderr
        if enabled is None:
            enabled = self.stream.isatty() or os.environ.get("RADIOSITY_PROGRESS") == "1"
        self.enabled = enabled and os.environ.get("RADIOSITY_PROGRESS") != "0"
        self.start = time.perf_counter()
        self._last = 0.0

    def update(self, done, note="", *, force=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        el = now - self.start
        if self.total:
            frac = min(max(done / self.total, 0.0), 1.0)
            bar = "#" * int(24 * frac) + "-" * (24 - int(24 * frac))
            eta = f" eta {el / frac - el:5.1f}s" if 0 < frac < 1 else ""
            msg = f"\r[{self.label}] [{bar}] {done}/{self.total} {el:6.1f}s{eta} {note}"
        else:
            msg = f"\r[{self.label}] {done} {el:6.1f}s {note}"
        self.stream.write(msg[:160].ljust(100))
        self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.update(self.total if self.total else "", "done" if exc[0] is None else "interrupted", force=True)
            self.stream.write("\n")
            self.stream.flush()
        return False
