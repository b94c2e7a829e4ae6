"""Reading the files a scene is made of: size-limited, checked reads that fail with a
:class:`SceneError` naming the file and the problem, and mesh files to planar polygons.

Shared by :mod:`radiosity.scene` (the TOML format) and :mod:`radiosity.scene.importer` (other formats).
"""

from __future__ import annotations

import io
import math
import stat
from pathlib import Path

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol

MAX_SCENE_BYTES = 16 << 20  #: largest scene file read
MAX_MESH_BYTES = 256 << 20  #: largest mesh file read
#: mesh file formats read (each self-contained: no material libraries or buffers in other files)
MESH_FORMATS = ("obj", "ply", "stl", "off", "glb")


class SceneError(ValueError):
    """A scene file is invalid; the message names the file, the object and the problem."""

    def __init__(self, path, obj, problem):
        self.path, self.obj, self.problem = str(path), obj, problem
        where = f"{path}: {obj}: " if obj else f"{path}: "
        super().__init__(where + problem)


def read_bytes_file(path, limit, what):
    """The bytes of a regular file of at most ``limit`` bytes, or a :class:`SceneError` naming the problem
    (missing, a directory or a device, unreadable, a symlink loop, too large)."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise SceneError(path, None, f"{what} not found") from None
    except OSError as e:  # a symlink loop, a name too long, no permission on a folder
        raise SceneError(path, None, f"cannot open the {what}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, a pipe or a socket)"
        raise SceneError(path, None, f"the {what} is {kind}")
    if st.st_size > limit:
        raise SceneError(path, None, f"the {what} is {st.st_size:,} bytes, over the limit of {limit:,}")
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise SceneError(path, None, f"cannot read the {what}: {e.strerror or e}") from None
    if len(data) > limit:
        raise SceneError(path, None, f"the {what} is over the limit of {limit:,} bytes")
    return data


def read_text_file(path, limit, what):
    """A UTF-8 text file (see :func:`read_bytes_file`)."""
    data = read_bytes_file(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise SceneError(path, None, f"the {what} is not UTF-8 text (byte {e.start}, line {line})") from None


def box_faces(center, size, rotate_y_deg=0.0):
    """The six outward-facing faces of a box rotated about +y.

    ``left``/``right`` are the -x/+x faces, ``front``/``back`` -z/+z,
    ``bottom``/``top`` -y/+y (before rotation).

    Returns
    -------
    dict of name -> (4, 3) float, counter-clockwise seen from outside
    """
    h = np.asarray(size, dtype=float) / 2
    c = np.asarray(center, dtype=float)
    a = math.radians(rotate_y_deg)
    rot = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    corner = {
        "top": [(-1, 1, -1), (-1, 1, 1), (1, 1, 1), (1, 1, -1)],
        "bottom": [(-1, -1, -1), (1, -1, -1), (1, -1, 1), (-1, -1, 1)],
        "left": [(-1, -1, -1), (-1, -1, 1), (-1, 1, 1), (-1, 1, -1)],
        "right": [(1, -1, -1), (1, 1, -1), (1, 1, 1), (1, -1, 1)],
        "front": [(-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1)],
        "back": [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
    }
    return {f: c + (np.array(v, dtype=float) * h) @ rot.T for f, v in corner.items()}


def mesh_polygons(data, file_type):
    """Planar polygons (with holes) of a triangle mesh file's bytes, coplanar neighbours merged.

    ``file_type`` is one of :data:`MESH_FORMATS`. The bytes are parsed with no access to other files
    (an OBJ's material library is not read). Text formats are decoded as UTF-8, else Latin-1 (OBJ
    comments in other encodings are common).

    Adjacent coplanar triangles (trimesh's facets) are merged by a 2D polygon
    union in their common plane; every other triangle stays a polygon of its own.

    Returns
    -------
    list of (outer (n, 3) float, holes list of (k, 3) float)
    """
    import trimesh

    if file_type in ("obj", "off"):
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            data = data.decode("latin-1").encode("utf-8")
    mesh = trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh", process=True)
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        return []
    tris = mesh.triangles
    groups = [np.asarray(f) for f in mesh.facets]
    in_facet = np.zeros(len(tris), dtype=bool)
    for g in groups:
        in_facet[g] = True
    groups += [np.array([k]) for k in np.nonzero(~in_facet)[0]]
    return [p for g in groups for p in coplanar_union(tris[g])]


def coplanar_union(tris):
    """The union of coplanar triangles as polygons with holes, in double precision: a 2D union
    (manifold3d, non-zero fill) in the plane of the first triangle.

    Parameters
    ----------
    tris : (m, 3, 3) float

    Returns
    -------
    list of (outer (n, 3) float, holes list of (k, 3) float)
    """
    import manifold3d

    t = np.asarray(tris, dtype=float)
    av = geo.area_vector(t[0])
    frame = geo.plane_frame(av, t[0, 0], t[0, 1] - t[0, 0])
    t2 = geo.to_2d(t.reshape(-1, 3), frame).reshape(-1, 3, 2)
    lo = t2.reshape(-1, 2).min(0)
    span = max(float(np.ptp(t2.reshape(-1, 2), axis=0).max()), 1e-300)
    unit = (t2 - lo) / span
    cs = manifold3d.CrossSection([tri if geo.signed_area_2d(tri) > 0 else tri[::-1] for tri in unit],
                                 manifold3d.FillRule.NonZero)
    # the union's vertices snapped back to the input's (tol.union_snap): neighbours keep sharing
    # their exact float64 vertices
    from scipy.spatial import cKDTree

    V, tree = t.reshape(-1, 3), cKDTree(t2.reshape(-1, 2))

    def lift(c):
        c = geo.remove_collinear_2d(np.asarray(c) * span + lo)
        P = geo.to_3d(c, frame)
        d, k = tree.query(c)
        near = d <= tol.union_snap * span
        P[near] = V[k[near]]
        return P

    out = []
    for comp in cs.decompose():
        contours = comp.to_polygons()
        k = int(np.argmax([geo.signed_area_2d(np.asarray(c)) for c in contours]))
        out.append((lift(contours[k]), [lift(c) for j, c in enumerate(contours) if j != k]))
    return out


def read_near(base_path, name, allow_outside, what, limit):
    """``(path, bytes)`` of the file ``name`` that the scene file ``base_path`` refers to, resolved
    from its folder; outside that folder only with ``allow_outside``."""
    base = base_path.parent.resolve()
    try:
        f = (base / name).resolve()
    except (OSError, RuntimeError) as e:
        raise SceneError(base_path, what, f"cannot resolve {name!r}: {e}") from None
    if not allow_outside and not f.is_relative_to(base):
        raise SceneError(base_path, what, f"{name!r} lies outside the file's folder {base}; pass "
                                          "--allow-outside-files (or set RADIOSITY_ALLOW_OUTSIDE_FILES=1)")
    return f, read_bytes_file(f, limit, what)


def decode_text(data):
    """A text file's bytes as text: UTF-8, else Latin-1."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")
