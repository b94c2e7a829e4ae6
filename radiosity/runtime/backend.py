"""Mitsuba 3 and Dr.Jit, set up safely.

Mitsuba's LLVM variants abort the process with LLVM 14 and 15 (instruction
selection fails on ``fminimum``) and work with LLVM 16 and newer. Dr.Jit picks
whatever ``libLLVM.so`` it finds, so before it is imported we point
``DRJIT_LIBLLVM_PATH`` at the newest libLLVM >= 16 on the machine. With none,
we point it at nothing: LLVM variants then fail with a clear error instead of
crashing, and ``scalar_rgb`` keeps working.

Everything that touches Mitsuba goes through :func:`mitsuba`.
"""

from __future__ import annotations

import glob
import os
import re
import sys

MIN_LLVM = 16
DEFAULT_VARIANT = os.environ.get("RADIOSITY_VARIANT", "llvm_ad_rgb")
SEARCH = [
    "/usr/lib/x86_64-linux-gnu/libLLVM*.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/lib/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
    "/opt/homebrew/opt/llvm/lib/libLLVM.dylib",
    "/usr/local/opt/llvm/lib/libLLVM.dylib",
]
INSTALL_HINT = ("install a libLLVM >= 16 (Debian/Ubuntu: 'apt-get install -y libllvm19') or set "
                "DRJIT_LIBLLVM_PATH to one, or use '--variant scalar_rgb'")


class BackendError(RuntimeError):
    """Mitsuba cannot run the requested variant on this machine."""


def llvm_version(path):
    """Major version of a libLLVM file from its name, or None."""
    name = os.path.basename(path)
    for pat in (r"libLLVM-(\d+)", r"libLLVM\.so\.(\d+)", r"libLLVM\.(\d+)\.dylib"):
        m = re.search(pat, name)
        if m:
            return int(m.group(1))
    m = re.search(r"llvm-(\d+)", path)
    return int(m.group(1)) if m else None


def find_libllvm():
    """libLLVM shared libraries on this machine, newest first.

    Returns
    -------
    list of (int, str)
        ``(major version, path)``; files whose version cannot be read are left out.
    """
    found = {}
    for pat in SEARCH:
        for p in glob.glob(pat):
            v = llvm_version(p)
            if v is not None and os.path.isfile(p):
                real = os.path.realpath(p)
                found.setdefault(real, (v, p))
    return sorted(found.values(), key=lambda t: (-t[0], t[1]))


_state = {"configured": False, "llvm": None, "problem": None}


def configure_llvm():
    """Point Dr.Jit at a working libLLVM before it is imported (idempotent).

    Returns
    -------
    str or None
        The libLLVM path in use, or None when there is no usable one.
    """
    if _state["configured"]:
        return _state["llvm"]
    _state["configured"] = True
    if "drjit" in sys.modules:  # too late to choose; trust the caller
        _state["llvm"] = os.environ.get("DRJIT_LIBLLVM_PATH")
        if _state["llvm"] is None:
            dr = sys.modules["drjit"]
            try:
                usable = bool(dr.has_backend(dr.JitBackend.LLVM))
            except Exception:  # noqa: BLE001 - an older Dr.Jit without has_backend
                usable = False
            if usable:
                _state["llvm"] = "(the libLLVM Dr.Jit loaded itself)"
            else:
                _state["problem"] = ("Dr.Jit was imported before radiosity could point it at a libLLVM, and "
                                     "found none itself (import radiosity first, or set DRJIT_LIBLLVM_PATH)")
        return _state["llvm"]
    given = os.environ.get("DRJIT_LIBLLVM_PATH")
    if given:
        v = llvm_version(os.path.realpath(given)) or llvm_version(given)
        if v is not None and v < MIN_LLVM:
            _state["problem"] = f"DRJIT_LIBLLVM_PATH={given} is LLVM {v}, which crashes Mitsuba's LLVM variants"
        elif not os.path.isfile(given):
            _state["problem"] = f"DRJIT_LIBLLVM_PATH={given} does not exist"
        else:
            _state["llvm"] = given
            return given
    good = [(v, p) for v, p in find_libllvm() if v >= MIN_LLVM]
    if good:
        _state["llvm"] = good[0][1]
        os.environ["DRJIT_LIBLLVM_PATH"] = good[0][1]
        if _state["problem"]:
            _state["problem"] = None
    else:
        if not _state["problem"]:
            bad = find_libllvm()
            found = f" (found only LLVM {', '.join(str(v) for v, _ in bad)})" if bad else ""
            _state["problem"] = "no libLLVM >= 16 found" + found
        # point Dr.Jit at nothing so that it never loads a crashing LLVM
        os.environ["DRJIT_LIBLLVM_PATH"] = os.path.join(os.path.dirname(__file__), "no-usable-libLLVM.so")
    return _state["llvm"]


def mitsuba(variant=None):
    """Import Mitsuba with ``variant`` set (default ``llvm_ad_rgb``).

    Raises
    ------
    BackendError
        When the variant cannot run here, with what to install.
    """
    variant = variant or DEFAULT_VARIANT
    configure_llvm()
    if variant.startswith("llvm") and _state["llvm"] is None:
        raise BackendError(f"Mitsuba variant {variant!r} needs LLVM: {_state['problem']}; {INSTALL_HINT}")
    import mitsuba as mi

    if variant not in mi.variants():
        raise BackendError(f"Mitsuba has no variant {variant!r} (available: {', '.join(mi.variants())})")
    if mi.variant() != variant:
        try:
            mi.set_variant(variant)
        except (ImportError, RuntimeError, AttributeError) as e:
            hint = "a CUDA GPU and driver" if variant.startswith("cuda") else INSTALL_HINT
            raise BackendError(f"Mitsuba variant {variant!r} cannot start here ({e}); it needs {hint}") from None
    return mi


def require_vectorised(variant, where):
    """Raise :class:`BackendError` when ``variant`` (None: the default) is a scalar one: the solver's
    shadow rays and the display's renders are batched, so they need a vectorised variant (a scalar
    variant path-traces references only)."""
    v = variant or DEFAULT_VARIANT
    if v.startswith("scalar"):
        raise BackendError(f"{where}: Mitsuba variant {v!r} is scalar; the solver and its renders need a vectorised "
                           f"variant (llvm_ad_rgb, or cuda_ad_rgb with a GPU); {v!r} path-traces references only")


#: the libraries whose versions shape results (Mitsuba and Dr.Jit render and trace; numpy, scipy and
#: numba compute; manifold3d, triangle and trimesh build polygons, meshes and masks; scikit-image,
#: OpenEXR, flip-evaluator and pyoidn score, store and denoise): the sweep's cache key and the
#: report's versions both come from this one list
RESULT_LIBRARIES = ("mitsuba", "drjit", "numpy", "scipy", "numba", "manifold3d", "triangle", "trimesh",
                    "scikit-image", "OpenEXR", "flip-evaluator", "pyoidn")


def library_versions():
    """``{name: version or None}`` of :data:`RESULT_LIBRARIES` as installed (None: not installed)."""
    import importlib.metadata as md

    out = {}
    for lib in RESULT_LIBRARIES:
        try:
            out[lib] = md.version(lib)
        except md.PackageNotFoundError:
            out[lib] = None
    return out


def versions():
    """Versions of the rendering stack, for metadata."""
    import drjit
    import mitsuba as mi

    return {"mitsuba": mi.__version__, "drjit": drjit.__version__, "libllvm": _state["llvm"]}
