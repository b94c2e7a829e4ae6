"""File output and input at the edges: EXR, PNG, PLY and JSON, all written atomically.

Every writer writes a temporary file beside its target and renames it into
place, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import shutil
import tempfile
from importlib import resources
from pathlib import Path

import numpy as np


def package_path(package, *parts):
    """The path of data installed with a package (``package_path("radiosity.scenes")``).

    The package data (built-in scenes, variants, thresholds, the reference store) is found
    through :mod:`importlib.resources`, so it is found wherever the package is installed.
    """
    root = resources.files(package)
    if not isinstance(root, Path):
        raise RuntimeError(f"package {package!r} is not installed as plain files ({root!r}); reinstall it unzipped")
    return root.joinpath(*parts)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.stem + ".", suffix=path.suffix + ".partial" + path.suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


class OutputError(ValueError):
    """An output path cannot be written (checked before any work starts)."""


def check_output(path, *, kind="folder", suffix=None):
    """Check, before any work, that ``path`` can be written as a ``kind`` (``"folder"`` or ``"file"``).

    Refuses a folder that is a file, a file that is a folder, a path under a file, a parent that cannot be
    written, and a file of another ``suffix`` (e.g. ``".exr"``). Returns ``Path(path)``.
    """
    path = Path(path)
    if suffix is not None and path.suffix.lower() != suffix:
        raise OutputError(f"{path}: the output must be a {suffix} file (got {path.suffix or 'no suffix'!r})")
    if path.exists() or path.is_symlink():
        if kind == "folder" and not path.is_dir():
            raise OutputError(f"{path}: exists and is not a folder")
        if kind == "file" and not path.is_file():
            raise OutputError(f"{path}: exists and is not a regular file")
    parent = path.parent
    while not parent.exists():
        if parent.is_symlink():
            raise OutputError(f"{path}: {parent} is a broken link")
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: cannot write in {parent}")
    return path


#: the manifest of a run's folder: the files the run wrote (paths relative to the folder)
MANIFEST = ".radiosity-run.json"


def _manifest_files(path):
    """The files a previous run's manifest in folder ``path`` lists (empty when it has none)."""
    try:
        data = json.loads((Path(path) / MANIFEST).read_text(encoding="utf-8"))
        files = data["files"]
        if data.get("written_by") != "radiosity" or not all(isinstance(f, str) for f in files):
            return set()
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return set()
    return {f for f in files if f and not Path(f).is_absolute() and ".." not in Path(f).parts}


def foreign_entries(path):
    """What folder ``path`` holds that no earlier run of this project wrote: sorted relative paths.

    An entry is the project's when its path is listed in the folder's manifest (:data:`MANIFEST`),
    or is a folder on the way to a listed file, or is the manifest itself. Everything else (a file,
    a link, an empty folder, a folder holding anything unlisted) is foreign.
    """
    path = Path(path)
    if not path.is_dir():
        return []
    ours = _manifest_files(path)
    parents = {str(q) for f in ours for q in Path(f).parents if str(q) != "."}
    out = []
    for root, dirs, files in os.walk(path):
        rel_root = Path(root).relative_to(path)
        for d in list(dirs):
            rel = (rel_root / d).as_posix()
            if rel not in parents or (Path(root) / d).is_symlink():
                out.append(rel + "/")
                dirs.remove(d)  # nothing under a foreign folder is looked at: it is kept whole
        for f in files:
            rel = (rel_root / f).as_posix()
            if rel not in ours and rel != MANIFEST:
                out.append(rel)
    return sorted(out)


def check_output_folder(path, *, overwrite=False):
    """Check, before any work, that a run may write its folder ``path``; returns ``Path(path)``.

    A folder may be written when it is absent, empty, or holds only an earlier run's files (those
    its manifest lists). A folder holding anything else is refused unless ``overwrite``: then the
    run's files are written into it beside what it holds, which is never removed.
    """
    path = check_output(path)
    foreign = foreign_entries(path)
    if foreign and not overwrite:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise OutputError(f"{path}: the folder holds files this project did not write ({shown}); give another "
                          f"--out, or --overwrite to write this run's files beside them (they are never removed)")
    return path


@contextlib.contextmanager
def atomic_dir(path, *, overwrite=False, command=None):
    """Yield a temporary folder beside ``path``; on success its files become the run in ``path``.

    The folder gets a manifest (:data:`MANIFEST`) of the files written. When ``path`` is absent,
    empty or holds only an earlier run's files, it is replaced whole: at every moment it is the old
    run, the new run or absent, never a mixture. When it holds anything else (refused unless
    ``overwrite``, see :func:`check_output_folder`), each file of the run is renamed into it, the
    earlier run's files that this run did not write are removed, and nothing else is touched.
    """
    path = check_output_folder(path, overwrite=overwrite)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    try:
        yield tmp
        files = sorted(p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file() or p.is_symlink())
        files = [f for f in files if f != MANIFEST]
        write_json(tmp / MANIFEST, {"written_by": "radiosity", "command": command, "files": files})
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        if path.exists() and foreign_entries(path):  # --overwrite (or files that appeared meanwhile)
            _merge_into(tmp, path, files)
            shutil.rmtree(tmp, ignore_errors=True)
            return
        old = None
        if path.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
            os.replace(path, old / "run")
        os.replace(tmp, path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _merge_into(tmp, path, files):
    """Rename the run's ``files`` from ``tmp`` into ``path``, which holds files of others; remove only
    the earlier run's files that this run did not write (and the folders they leave empty)."""
    stale = _manifest_files(path) - set(files)
    for rel in files:
        target = path / rel
        if target.is_dir() and not target.is_symlink():
            raise OutputError(f"{target}: a folder is in the way of this run's file {rel}")
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / rel, target)
    for rel in sorted(stale, reverse=True):
        target = path / rel
        if target.is_file() or target.is_symlink():
            target.unlink()
        for q in Path(rel).parents:  # the folders the run made, once empty
            if str(q) != "." and (path / q).is_dir() and not any((path / q).iterdir()):
                (path / q).rmdir()
    os.replace(tmp / MANIFEST, path / MANIFEST)


def jsonable(x):
    """``x`` as JSON types: records (anything with ``to_json``) and dataclasses as dicts, tuples as
    lists, numpy arrays and scalars as Python values, paths as strings, and NaN and infinities as
    None (strict JSON has no such numbers; a reader takes None as "not a number")."""
    if hasattr(x, "to_json") and not isinstance(x, type):
        return x.to_json()
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


def write_json(path, obj):
    """``obj`` (:func:`jsonable`) as strict JSON, written atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            json.dump(jsonable(obj), f, indent=2, sort_keys=False, allow_nan=False)
            f.write("\n")


def write_exr(path, rgb, *, variance=None, header=None):
    """Write linear RGB float32 (and optionally a float16 variance layer) as a ZIP-compressed EXR.

    Parameters
    ----------
    rgb : (h, w, 3) float
    variance : (h, w, 3) float, optional
        Stored as the layer ``variance.RGB``, single precision with the mantissa rounded to 10 bits
        (half precision's; its range is too narrow for the variances of clean references, whose
        darker pixels it would round to 0).
    header : dict of str -> str, optional
        Extra string attributes.
    """
    import OpenEXR

    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (h, w, 3) image, got shape {rgb.shape}")
    channels = {"RGB": rgb}
    if variance is not None:
        channels["variance.RGB"] = _round_mantissa(np.ascontiguousarray(variance, dtype=np.float32), 10)
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for k, v in (header or {}).items():
        hdr[k] = str(v)
    with atomic_path(path) as tmp:
        OpenEXR.File(hdr, channels).write(tmp)


def _round_mantissa(x, bits):
    """float32 ``x`` rounded to ``bits`` mantissa bits (to nearest; the rest zero: compresses well)."""
    u = x.view(np.uint32).astype(np.uint64)
    drop = 23 - bits
    u = ((u + (1 << (drop - 1))) >> drop) << drop
    return u.astype(np.uint32).view(np.float32)


def read_exr(path, layer="RGB"):
    """Read one RGB layer of an EXR as ``(h, w, 3) float32``."""

    return read_exr_file(path, layer)[0]


class ImageError(ValueError):
    """An image file cannot be read (missing, not an EXR, truncated, corrupt, without the layer)."""


class MissingLayerError(ImageError):
    """The EXR has no layer of that name."""


def read_exr_file(path, layer="RGB"):
    """Read one RGB layer of an EXR and its header: ``((h, w, 3) float32, dict)``.

    Raises :class:`ImageError` naming the file and the problem.
    """
    import OpenEXR

    path = Path(path)
    if not path.exists():
        raise ImageError(f"{path}: no such image")
    if not path.is_file():
        raise ImageError(f"{path}: not a regular file")
    try:
        f = OpenEXR.File(str(path))
        ch = f.channels()
        header = dict(f.header())
        if layer not in ch:
            raise MissingLayerError(f"{path}: no layer {layer!r} (has {', '.join(ch)})")
        px = np.asarray(ch[layer].pixels, dtype=np.float32)
    except ImageError:
        raise
    except Exception as e:  # OpenEXR raises RuntimeError, ValueError, ... on damaged files
        raise ImageError(f"{path}: cannot read it as an EXR image ({type(e).__name__}: {e})") from None
    if px.ndim != 3 or px.shape[2] != 3:
        raise ImageError(f"{path}: layer {layer!r} has shape {px.shape}, not (h, w, 3)")
    return px, header


def tonemap(rgb, exposure=0.0):
    """Linear HDR to 8-bit sRGB: scale by ``2**exposure``, clip, sRGB curve.

    ``(h, w, 3) float -> (h, w, 3) uint8``
    """
    x = np.clip(np.asarray(rgb, dtype=np.float64) * 2.0 ** exposure, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(s * 255).astype(np.uint8)


def write_png(path, image):
    """Write an ``(h, w, 3)`` uint8 image (or a float image, tone-mapped) as PNG."""
    import imageio.v3 as iio

    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = tonemap(img)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, img, extension=".png")


def write_ply(path, vertices, faces, *, colors=None, face_colors=None, double=False):
    """Binary little-endian PLY of a triangle mesh.

    Parameters
    ----------
    vertices : (n, 3) float
        Written as float32, or float64 with ``double`` (exact coordinates).
    faces : (m, 3) int
    colors : (n, 3) uint8, optional
        Per-vertex colours.
    face_colors : (m, 3) uint8, optional
        Per-face colours.
    """
    v = np.asarray(vertices, dtype=np.float64 if double else np.float32)
    f = np.asarray(faces, dtype=np.int32)
    kind, code = ("double", "<f8") if double else ("float", "<f4")
    head = ["ply", "format binary_little_endian 1.0", f"element vertex {len(v)}",
            f"property {kind} x", f"property {kind} y", f"property {kind} z"]
    vdt = [("x", code), ("y", code), ("z", code)]
    if colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
        vdt += [("r", "u1"), ("g", "u1"), ("b", "u1")]
    head += [f"element face {len(f)}", "property list uchar int vertex_indices"]
    fdt = [("n", "u1"), ("i", "<i4", (3,))]
    if face_colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
        fdt += [("r", "u1"), ("g", "u1"), ("b", "u1")]
    head.append("end_header")
    va = np.empty(len(v), dtype=vdt)
    va["x"], va["y"], va["z"] = v[:, 0], v[:, 1], v[:, 2]
    if colors is not None:
        c = np.asarray(colors, dtype=np.uint8)
        va["r"], va["g"], va["b"] = c[:, 0], c[:, 1], c[:, 2]
    fa = np.empty(len(f), dtype=fdt)
    fa["n"] = 3
    fa["i"] = f
    if face_colors is not None:
        c = np.asarray(face_colors, dtype=np.uint8)
        fa["r"], fa["g"], fa["b"] = c[:, 0], c[:, 1], c[:, 2]
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(("\n".join(head) + "\n").encode("ascii"))
            fh.write(va.tobytes())
            fh.write(fa.tobytes())
