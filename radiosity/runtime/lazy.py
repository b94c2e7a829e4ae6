"""Public names of a package imported from their modules on first use (PEP 562), so that importing
one module of a stage does not import the whole stage."""

from __future__ import annotations

import importlib


def lazy_exports(package, exports):
    """``(__getattr__, __all__)`` for ``package`` whose names ``exports`` (``{name: module}``) are
    looked up in their modules when first asked for."""

    def __getattr__(name):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(exports[name]), name)

    return __getattr__, sorted(exports)
