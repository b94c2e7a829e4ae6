"""Test configuration: strict invariant checks on, progress displays off."""

import os

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.tolerances import tol  # noqa: E402

tol.strict = True
