"""Test configuration: strict invariant checks on, progress displays off."""

import os

os.environ.setdefault("RADIOSITY_PROGRESS", "0")

from radiosity.tolerances import tol  # noqa: E402

tol.strict = True

from hypothesis import settings  # noqa: E402

# property-based tests draw the same examples every run (results are deterministic)
settings.register_profile("deterministic", derandomize=True, database=None)
settings.load_profile("deterministic")
