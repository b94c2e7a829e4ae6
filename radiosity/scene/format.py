"""Scenes of planar polygons: the TOML format, its validation, and the loaded scene.

One scene description drives both the radiosity solver and Mitsuba, through
one camera. A scene file is strict: an unknown key anywhere is an error, and
every error names the file, the object and the problem. Nothing is returned
until the whole file has been checked.

See ``docs/scene-format.md`` for every key.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.io.files import package_path
from radiosity.runtime.resources import MAX_RENDER_SAMPLES
from radiosity.scene.files import (
    MAX_MESH_BYTES,
    MAX_SCENE_BYTES,
    MESH_FORMATS,
    SceneError,
    box_faces,
    mesh_polygons,
    read_bytes_file,
    read_text_file,
)
from radiosity.scene.model import Camera, Material, Scene, Surface, scene_hash, twin_pairs

#: the built-in scenes (package data of ``radiosity.scenes``, the repository's ``scenes/``)
SCENE_DIR = package_path("radiosity.scenes")
BOX_FACES = ("top", "bottom", "left", "right", "front", "back")
MAX_POLYGON_VERTICES = 50_000  #: vertices of one polygon, holes included



#: built-in scenes of real size (thousands of polygons): the tests that mesh and solve every
#: built-in scene leave them to the benchmarks
LARGE_SCENES = ("office",)


def builtin_scenes(large=True):
    """Names of the built-in scenes (the TOML files in ``scenes/``); ``large=False`` leaves out
    :data:`LARGE_SCENES`."""
    return sorted(p.stem for p in SCENE_DIR.glob("*.toml") if large or p.stem not in LARGE_SCENES)


def resolve_scene_path(name_or_path) -> Path:
    """A built-in scene name or a path to a scene file."""
    p = Path(name_or_path)
    if p.suffix.lower() in (".toml", ".xml", ".obj") or p.exists():
        return p
    cand = SCENE_DIR / f"{name_or_path}.toml"
    if cand.exists():
        return cand
    raise SceneError(name_or_path, None,
                     f"no such scene file, and not a built-in scene (built-in: {', '.join(builtin_scenes())})")


def load_scene(name_or_path, *, allow_outside=None) -> Scene:
    """Load and validate a scene by built-in name or path.

    ``allow_outside``: mesh files may lie outside the scene file's folder (default: the environment
    variable ``RADIOSITY_ALLOW_OUTSIDE_FILES`` set to 1; the command line's ``--allow-outside-files``).

    Raises
    ------
    SceneError
        On any problem, naming the file, the object and the problem.
    """
    path = resolve_scene_path(name_or_path)
    if allow_outside is None:
        allow_outside = os.environ.get("RADIOSITY_ALLOW_OUTSIDE_FILES", "") not in ("", "0")
    if path.suffix.lower() in (".xml", ".obj"):
        # another format (radiosity.scene.importer): what it holds that the scene does not keep is noted
        import warnings

        from radiosity.scene.importer import ImportNote, import_scene

        data, notes = import_scene(path, allow_outside=allow_outside)
        for note in notes:
            warnings.warn(ImportNote(f"{path.name}: {note}"), stacklevel=2)
        return parse_scene(data, path, allow_outside=allow_outside)
    text = read_text_file(path, MAX_SCENE_BYTES, "scene file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(path, None, f"not valid TOML: {e}") from None
    except RecursionError:
        raise SceneError(path, None, "not valid TOML: nested too deeply") from None
    return parse_scene(data, path, allow_outside=allow_outside)


def parse_scene(data: dict, path, name=None, *, allow_outside=None) -> Scene:
    """Validate a parsed scene dictionary (the TOML document) into a :class:`Scene`.

    ``path`` is used in error messages and to resolve mesh files (under its folder unless
    ``allow_outside``, see :func:`load_scene`).
    """
    path = Path(path)
    if allow_outside is None:
        allow_outside = os.environ.get("RADIOSITY_ALLOW_OUTSIDE_FILES", "") not in ("", "0")
    p = _Parser(path, allow_outside)
    p.keys(data, None, required={"camera"}, optional={"description", "materials", "polygon", "box", "mesh"})
    description = data.get("description", "")
    if not isinstance(description, str):
        p.fail(None, "'description' must be a string")
    camera = p.camera(data["camera"])
    materials = {}
    mats = data.get("materials", {})
    if not isinstance(mats, dict):
        p.fail(None, "'materials' must be a table of tables")
    for mname, m in mats.items():
        materials[mname] = p.material(mname, m)

    surfaces = []
    for i, poly in enumerate(p.array_of_tables(data, "polygon")):
        surfaces.append(p.polygon(i, poly, materials))
    for i, box in enumerate(p.array_of_tables(data, "box")):
        surfaces.extend(p.box(i, box, materials))
    for i, mesh in enumerate(p.array_of_tables(data, "mesh")):
        surfaces.extend(p.mesh(i, mesh, materials))

    seen = {}
    for s in surfaces:
        if s.name in seen:
            p.fail(f"surface {s.name!r}", f"duplicate name (also used by a {seen[s.name]})")
        seen[s.name] = s.origin_kind
    if not surfaces:
        p.fail(None, "the scene has no polygons")
    if not any(materials[s.material].emissive for s in surfaces):
        p.fail(None, "the scene has no emitter (no surface has a material with positive radiance)")
    p.check_range(surfaces)
    p.check_overlaps(surfaces)

    scene = Scene(name=name or path.stem, path=path, description=description, materials=materials,
                  surfaces=surfaces, camera=camera)
    scene.digest = scene_hash(scene)
    return scene


class _Parser:
    def __init__(self, path, allow_outside=False):
        self.path = path
        self.allow_outside = allow_outside

    def fail(self, obj, problem):
        raise SceneError(self.path, obj, problem)

    def keys(self, table, obj, required=(), optional=()):
        if not isinstance(table, dict):
            self.fail(obj, "must be a table")
        allowed = set(required) | set(optional)
        for k in table:
            if k not in allowed:
                self.fail(obj, f"unknown key {k!r} (allowed: {', '.join(sorted(allowed))})")
        for k in required:
            if k not in table:
                self.fail(obj, f"missing key {k!r}")

    def check_range(self, surfaces):
        """Refuse a scene that float32 (the shadow rays, the renderer) cannot hold."""
        pts = np.concatenate([s.outer for s in surfaces])
        diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        far = float(np.abs(pts).max())
        if diag < tol.size_abs_min or far > tol.size_abs_max:
            self.fail(None, f"the scene's size ({diag:.3g}) or its farthest coordinate ({far:.3g}) is outside "
                            f"[{tol.size_abs_min:g}, {tol.size_abs_max:g}], which float32 rays cannot hold: "
                            "rescale the scene")
        step = far * 2.0 ** -23
        if tol.ray_offset * diag < tol.float32_ulps * step:
            self.fail(None, f"the scene ({diag:.4g} across) lies {far:.4g} from the origin: float32 rays cannot "
                            f"resolve its shadows there (the ray offset {tol.ray_offset * diag:.3g} is under "
                            f"{tol.float32_ulps:g} float32 steps of {step:.3g}); translate it nearer the origin "
                            f"(within {tol.ray_offset * diag / (tol.float32_ulps * 2.0 ** -23):.4g})")

    def check_overlaps(self, surfaces):
        """Refuse two surfaces that face the same way in one plane and overlap: their energy would count
        twice (a surface lying on another facing the other way, like a box standing on the floor, is
        allowed, and so is a side of a two-sided plate: :func:`twin_pairs`)."""
        if len(surfaces) < 2:
            return
        allp = np.concatenate([s.outer for s in surfaces])
        # the sides of a two-sided plate (an importer's twins) lying on another surface are no double
        # count: its back faces the other's front only where the plate covers it
        paired = {k for pair in twin_pairs(surfaces, float(np.linalg.norm(allp.max(0) - allp.min(0)))) for k in pair}
        info = []
        for s in surfaces:
            av = geo.area_vector(s.outer)
            n = av / np.linalg.norm(av)
            info.append((n, float(n @ s.outer[0]), s.outer.min(axis=0), s.outer.max(axis=0),
                         geo.diameter(s.outer)))
        normals = np.array([x[0] for x in info])
        lo = np.array([x[2] for x in info])
        hi = np.array([x[3] for x in info])
        diam = np.array([x[4] for x in info])
        # sweep along x: of two surfaces whose boxes meet, the one starting later starts within the
        # other's x-extent (padded by the largest tolerance): each surface is tested against those
        # after it in the order of their starts, up to its own end, found by bisection
        pad_max = tol.planarity * float(diam.max())
        order = np.argsort(lo[:, 0], kind="stable")
        starts = lo[order, 0]
        for p, i in enumerate(order):
            s = surfaces[i]
            n, d, _, _, dm = info[i]
            j = np.sort(order[p + 1:np.searchsorted(starts, hi[i, 0] + pad_max, side="right")])
            pad = tol.planarity * np.maximum(dm, diam[j])[:, None]
            cand = j[(normals[j] @ n > 1 - 1e-9)
                     & np.all(lo[j] <= hi[i] + pad, axis=1) & np.all(hi[j] >= lo[i] - pad, axis=1)]
            for k in cand:
                t = surfaces[k]
                if i in paired or k in paired:
                    continue
                if np.abs(t.outer @ n - d).max() > tol.planarity * max(dm, info[k][4]):
                    continue
                frame = geo.plane_frame(n, s.outer[0], s.outer[1] - s.outer[0])
                o2 = geo.to_2d(s.outer, frame).min(axis=0)
                a = (_section(s, frame, o2, dm) ^ _section(t, frame, o2, dm)).area() * dm * dm
                if a > tol.area_overlap * min(s.area, t.area):
                    self.fail(f"surfaces {s.name!r} and {t.name!r}",
                              f"overlap in one plane, facing the same way (over {a:.4g}, "
                              f"{100 * a / min(s.area, t.area):.3g} % of the smaller): their light would count "
                              "twice; remove one or cut it")

    def array_of_tables(self, data, key):
        v = data.get(key, [])
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            self.fail(None, f"'{key}' must be an array of tables ([[{key}]])")
        return v

    def number(self, obj, key, v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(obj, f"'{key}' must be a number, got {v!r}")
        if not math.isfinite(v):
            self.fail(obj, f"'{key}' is not finite ({v})")
        return float(v)

    def vector(self, obj, key, v, n=3):
        if not isinstance(v, list) or len(v) != n:
            self.fail(obj, f"'{key}' must be a list of {n} numbers, got {v!r}")
        return np.array([self.number(obj, key, x) for x in v])

    def points(self, obj, key, v):
        if not isinstance(v, list):
            self.fail(obj, f"'{key}' must be a list of [x, y, z] points")
        pts = np.array([self.vector(obj, key, x) for x in v]).reshape(-1, 3)
        return pts

    def name(self, obj, table):
        n = table.get("name")
        if not isinstance(n, str) or not n:
            self.fail(obj, "'name' must be a non-empty string")
        if not n.isprintable():
            self.fail(obj, f"'name' {n!r} holds control characters (names go into XML and reports)")
        return n

    def camera(self, c):
        obj = "camera"
        self.keys(c, obj, required={"origin", "target", "up", "fov", "resolution"})
        origin = self.vector(obj, "origin", c["origin"])
        target = self.vector(obj, "target", c["target"])
        up = self.vector(obj, "up", c["up"])
        fov = self.number(obj, "fov", c["fov"])
        if not 0 < fov < 180:
            self.fail(obj, f"'fov' must be in (0, 180) degrees, got {fov}")
        res = c["resolution"]
        if (not isinstance(res, list) or len(res) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in res)):
            self.fail(obj, f"'resolution' must be [width, height] positive integers, got {res!r}")
        if res[0] * res[1] > MAX_RENDER_SAMPLES:
            self.fail(obj, f"'resolution' {res[0]} x {res[1]} is {res[0] * res[1]:,} pixels, over the "
                           f"{MAX_RENDER_SAMPLES:,} samples Mitsuba renders at once")
        fwd = target - origin
        if np.linalg.norm(fwd) == 0:
            self.fail(obj, "'target' equals 'origin'")
        if np.linalg.norm(np.cross(fwd, up)) <= 1e-9 * np.linalg.norm(fwd) * max(np.linalg.norm(up), 1e-300):
            self.fail(obj, "'up' is zero or parallel to the viewing direction")
        return Camera(origin, target, up, fov, (int(res[0]), int(res[1])))

    def material(self, mname, m):
        obj = f"material {mname!r}"
        if not mname or not mname.isprintable():
            self.fail(obj, "a material's name must be non-empty, without control characters")
        self.keys(m, obj, required={"reflectance"}, optional={"radiance"})
        rho = self.vector(obj, "reflectance", m["reflectance"])
        if np.any(rho < 0) or np.any(rho >= 1):
            self.fail(obj, f"reflectance {rho.tolist()} outside [0, 1) (a reflectance of 1 or more makes the "
                           "radiosity system singular)")
        le = self.vector(obj, "radiance", m.get("radiance", [0.0, 0.0, 0.0]))
        if np.any(le < 0):
            self.fail(obj, f"negative radiance {le.tolist()}")
        return Material(mname, rho, le)

    def check_material(self, obj, table, materials):
        mat = table.get("material")
        if not isinstance(mat, str):
            self.fail(obj, "'material' must be a string")
        if mat not in materials:
            self.fail(obj, f"unknown material {mat!r} (defined: {', '.join(sorted(materials)) or 'none'})")
        return mat

    def make_surface(self, obj, name, mat, outer, holes, kind):
        """Validate one polygon with holes and build its :class:`Surface`."""
        if len(outer) < 3:
            self.fail(obj, f"fewer than 3 vertices ({len(outer)})")
        nv = len(outer) + sum(len(h) for h in holes)
        if nv > MAX_POLYGON_VERTICES:
            self.fail(obj, f"{nv:,} vertices, over the limit of {MAX_POLYGON_VERTICES:,} per polygon (its checks and "
                           "its convex decomposition would take minutes and gigabytes): split it")
        for h, hole in enumerate(holes):
            if len(hole) < 3:
                self.fail(obj, f"hole {h} has fewer than 3 vertices ({len(hole)})")
        allpts = np.concatenate([outer] + list(holes))
        diam = geo.diameter(allpts)
        av = geo.area_vector(outer)
        a_outer = float(np.linalg.norm(av))
        if diam == 0 or a_outer <= tol.area * diam * diam:
            self.fail(obj, f"zero or near-zero area ({a_outer:.3g}, below {tol.area:g} x diameter^2)")
        normal = av / a_outer
        dev = np.abs((allpts - outer.mean(axis=0)) @ normal)
        if dev.max() > tol.planarity * diam:
            self.fail(obj, f"non-planar: a vertex lies {dev.max():.4g} from the polygon's plane "
                           f"(tolerance {tol.planarity:g} x diameter = {tol.planarity * diam:.4g})")
        frame = geo.plane_frame(normal, outer[0], outer[1] - outer[0])
        o2 = geo.to_2d(outer, frame)
        if geo.contour_self_intersections(o2):
            i, j = geo.contour_self_intersections(o2)[0]
            self.fail(obj, f"self-intersecting contour (edges {i} and {j} cross)")
        fixed_holes = []
        h2s = []
        for h, hole in enumerate(holes):
            h2 = geo.to_2d(hole, frame)
            if geo.contour_self_intersections(h2):
                self.fail(obj, f"hole {h} is a self-intersecting contour")
            # contours that do not meet: one vertex of the hole tells on which side it all lies
            if geo.contours_intersect(o2, h2) or not geo.points_in_contour(h2[:1], o2).all():
                self.fail(obj, f"hole {h} is not strictly inside the polygon")
            for g, other in enumerate(h2s):
                if geo.contours_intersect(other, h2) or geo.points_in_contour(h2[:1], other).any() \
                        or geo.points_in_contour(other[:1], h2).any():
                    self.fail(obj, f"holes {g} and {h} overlap")
            if abs(geo.signed_area_2d(h2)) <= tol.area * diam * diam:
                self.fail(obj, f"hole {h} has zero or near-zero area")
            h2s.append(h2)
            fixed_holes.append(hole[::-1].copy() if geo.signed_area_2d(h2) > 0 else hole.copy())
        return Surface(name=name, material=mat, outer=outer.copy(), holes=fixed_holes, origin_kind=kind)

    def polygon(self, i, t, materials):
        obj = f"polygon {t.get('name', '#%d' % i)!r}"
        self.keys(t, obj, required={"name", "material", "vertices"}, optional={"holes"})
        name = self.name(obj, t)
        mat = self.check_material(obj, t, materials)
        outer = self.points(obj, "vertices", t["vertices"])
        holes_in = t.get("holes", [])
        if not isinstance(holes_in, list):
            self.fail(obj, "'holes' must be a list of contours")
        holes = [self.points(obj, "holes", h) for h in holes_in]
        return self.make_surface(obj, name, mat, outer, holes, "polygon")

    def box(self, i, t, materials):
        obj = f"box {t.get('name', '#%d' % i)!r}"
        self.keys(t, obj, required={"name", "material", "center", "size"}, optional={"rotate_y", "faces"})
        name = self.name(obj, t)
        mat = self.check_material(obj, t, materials)
        center = self.vector(obj, "center", t["center"])
        size = self.vector(obj, "size", t["size"])
        if np.any(size <= 0):
            self.fail(obj, f"'size' must be positive, got {size.tolist()}")
        angle = self.number(obj, "rotate_y", t.get("rotate_y", 0.0))
        faces = t.get("faces", list(BOX_FACES))
        if not isinstance(faces, list) or not faces or any(f not in BOX_FACES for f in faces) \
                or len(set(faces)) != len(faces):
            self.fail(obj, f"'faces' must be a non-empty list of distinct names from {list(BOX_FACES)}, got {faces!r}")
        return [self.make_surface(obj, f"{name}.{f}", mat, pts, [], "box")
                for f, pts in box_faces(center, size, angle).items() if f in faces]

    def mesh(self, i, t, materials):
        obj = f"mesh {t.get('name', '#%d' % i)!r}"
        self.keys(t, obj, required={"name", "material", "file"}, optional={"scale", "translate"})
        name = self.name(obj, t)
        mat = self.check_material(obj, t, materials)
        if not isinstance(t["file"], str) or not t["file"]:
            self.fail(obj, "'file' must be a non-empty string")
        f = self.mesh_file(obj, t["file"])
        scale = self.number(obj, "scale", t.get("scale", 1.0))
        if scale <= 0:
            self.fail(obj, f"'scale' must be positive, got {scale}")
        translate = self.vector(obj, "translate", t.get("translate", [0.0, 0.0, 0.0]))
        try:
            data = read_bytes_file(f, MAX_MESH_BYTES, "mesh file")
        except SceneError as e:
            self.fail(obj, f"{e.problem}: {f}")
        try:
            polys = mesh_polygons(data, f.suffix[1:].lower())
        except Exception as e:  # trimesh raises many kinds
            self.fail(obj, f"cannot read mesh file {f}: {type(e).__name__}: {e}")
        if not polys:
            self.fail(obj, f"mesh file {f} has no triangles")
        out = []
        for k, (outer, holes) in enumerate(polys):
            out.append(self.make_surface(f"{obj} facet {k}", f"{name}.{k}", mat, outer * scale + translate,
                                         [h * scale + translate for h in holes], "mesh"))
        return out


    def mesh_file(self, obj, name):
        """The mesh file ``name`` (relative to the scene file's folder), checked: a known format, and under
        the scene's folder unless allowed otherwise."""
        base = self.path.parent.resolve()
        try:
            f = (base / name).resolve()
        except (OSError, RuntimeError) as e:  # a symlink loop
            self.fail(obj, f"cannot resolve mesh file {name!r}: {e}")
        if not self.allow_outside and not f.is_relative_to(base):
            self.fail(obj, f"mesh file {name!r} lies outside the scene's folder {base} (it resolves to {f}); "
                           "pass --allow-outside-files (or set RADIOSITY_ALLOW_OUTSIDE_FILES=1) to read it")
        if f.suffix[1:].lower() not in MESH_FORMATS:
            self.fail(obj, f"mesh file {name!r}: format {f.suffix or '(none)'!r} is not read "
                           f"(formats: {', '.join(MESH_FORMATS)}; each self-contained)")
        return f


def _section(surf, frame, origin, unit):
    """A surface as a manifold3d ``CrossSection`` in ``frame``, shifted by ``origin`` and in units of
    ``unit`` (the polygon algebra's grid is absolute)."""
    import manifold3d

    contours = [geo.to_2d(surf.outer, frame)] + [geo.to_2d(h, frame) for h in surf.holes]
    return manifold3d.CrossSection([(c - origin) / unit for c in contours], manifold3d.FillRule.EvenOdd)
