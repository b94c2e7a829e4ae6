"""Scenes from other formats: Mitsuba 3 XML and OBJ (with its MTL), as this project's scene data.

:func:`import_scene` turns a file into the dictionary that :func:`radiosity.scene.parse_scene`
validates (the TOML document's structure: ``camera``, ``materials``, ``[[polygon]]``), plus notes
naming everything the file holds that the solver does not use. Anything that would change the
scene and cannot be represented is an error naming the file, the element and the problem; nothing
is dropped without a note.

Mitsuba XML: ``rectangle``, ``cube``, ``obj`` and ``ply`` shapes with ``to_world`` transforms;
``diffuse`` BSDFs (``twosided``, with one BSDF or a front and a back, gives each polygon a
back-facing twin); ``area`` emitters; the
``perspective`` sensor and its film. Files written by :func:`radiosity.mitsuba_scene.export_xml`
come back with the same scene hash (their ids carry the names, their PLY files the contours).

OBJ: faces are polygons (n-gons kept whole); ``usemtl`` picks the MTL material, whose ``Kd`` is
the reflectance and ``Ke`` the radiance (:mod:`radiosity.objfile`). An OBJ has no camera:
:func:`radiosity.objfile.default_camera` places one where it sees the most front-facing surface
(edit ``[camera]`` in the written TOML).
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .facets import clean_faces, clean_note, clean_triangles, mesh_loops, triangle_polygons  # noqa: F401
from .objfile import obj_scene, read_obj
from .scenefiles import (
    MAX_MESH_BYTES,
    MAX_SCENE_BYTES,
    SceneError,
    box_faces,
    decode_text,
    read_near,
    read_text_file,
)


class ImportNote(UserWarning):
    """Something an imported file holds that the scene does not keep (a note, not an error)."""


#: file suffixes read as scenes besides TOML
FORMATS = (".xml", ".obj")
#: XML elements with no meaning for the solver: accepted with a note
_IGNORED_XML = {"integrator": "the solver computes the light transport itself",
                "sampler": "the renderer's own sampling is used",
                "rfilter": "the renderer's own pixel filter is used"}
#: film and sensor properties with no meaning for the solver's images
_IGNORED_PROPS = {"near_clip", "far_clip", "pixel_format", "component_format", "file_format", "banner",
                  "sample_border", "high_quality_edges", "shutter_open", "shutter_close",
                  "focus_distance"}  # a pinhole camera: the focus distance does not change its image
_ID = re.compile(r"^[sm]\d{5} (.+)$", re.S)
#: the id of an exported two-sided BSDF: the back surface's index and exact name
_BACK_ID = re.compile(r"^b\d{5} (.+)$", re.S)
#: OBJ statements the solver has no use for (texture coordinates, normals, smoothing groups...)


def import_scene(path, *, allow_outside=False, approximate_materials=False):
    """The scene data of a Mitsuba XML or OBJ file.

    ``allow_outside``: files it refers to (meshes, material libraries) may lie outside its folder.
    ``approximate_materials``: an OBJ's materials that are not diffuse are approximated as diffuse,
    each with a note (:func:`radiosity.objfile.read_mtl`), instead of refused.

    Returns
    -------
    data : dict
        For :func:`radiosity.scene.parse_scene`.
    notes : list of str
        What the file holds that the scene does not keep, and why.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".xml":
        return _XmlImport(path, allow_outside).run()
    if suffix == ".obj":
        return obj_scene(path, allow_outside, approximate_materials)
    raise SceneError(path, None, f"not an importable format {path.suffix!r} (formats: {', '.join(FORMATS)})")


# ----------------------------------------------------------------------------
# Writing the data as TOML
# ----------------------------------------------------------------------------

def _toml_value(v):
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            raise ValueError(f"non-finite number {x} in a scene")
        return repr(x)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def to_toml(data, header=None):
    """The scene data as a TOML document (the keys of the scene format; floats exact)."""
    lines = [f"# {line}" for line in (header or "").splitlines()]
    if "description" in data:
        lines.append(f"description = {_toml_value(data['description'])}")
    lines += ["", "[camera]"] + [f"{k} = {_toml_value(v)}" for k, v in data["camera"].items()]
    for name, m in data.get("materials", {}).items():
        lines += ["", f"[materials.{_toml_value(name)}]"] + [f"{k} = {_toml_value(v)}" for k, v in m.items()]
    for p in data.get("polygon", []):
        lines += ["", "[[polygon]]"] + [f"{k} = {_toml_value(v)}" for k, v in p.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


def _rotation(axis, deg):
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = math.radians(deg)
    c, s = math.cos(t), math.sin(t)
    x, y, z = a
    R = np.array([[c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
                  [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
                  [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)]])
    M = np.eye(4)
    M[:3, :3] = R
    return M


def lookat(origin, target, up):
    """Mitsuba's ``lookat`` matrix ``(4, 4)``: columns left, up, direction, origin."""
    o, t, u = (np.asarray(x, dtype=float) for x in (origin, target, up))
    d = t - o
    d /= np.linalg.norm(d)
    left = np.cross(u, d)
    left /= np.linalg.norm(left)
    nu = np.cross(d, left)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = left, nu, d, o
    return M


class _XmlImport:
    def __init__(self, path, allow_outside):
        self.path, self.allow_outside = path, allow_outside
        self.notes, self.defaults = [], {}
        self.bsdfs = {}  # id -> (reflectance, back: None or (back id, back reflectance, back name))
        self.emitters = {}  # id -> radiance of a top-level area emitter

    def fail(self, el, problem):
        raise SceneError(self.path, self.where(el), problem)

    def where(self, el):
        if el is None:
            return None
        if el.get("type") is None and el.get("name") is not None:  # a property: <float name='fov'>
            return f"<{el.tag} name={el.get('name')!r}>"
        ident = el.get("id") or el.get("name")
        return f"<{el.tag} type={el.get('type')!r}{f' id={ident!r}' if ident else ''}>"

    def attr(self, el, key, default=None):
        v = el.get(key)
        if v is None:
            if default is None:
                self.fail(el, f"needs the attribute {key!r}")
            return default
        for name, val in self.defaults.items():
            v = v.replace(f"${name}", val)
        if "$" in v:
            self.fail(el, f"{key}={v!r} names a parameter with no <default>")
        return v

    def numbers(self, el, key="value", n=None):
        """The numbers of an attribute (commas or spaces between); with ``n``: one or ``n`` of them."""
        try:
            xs = [float(x) for x in self.attr(el, key).replace(",", " ").split()]
        except ValueError:
            self.fail(el, f"{key}={el.get(key)!r} is not a list of numbers")
        if n is not None and len(xs) not in (1, n):
            self.fail(el, f"{key} needs 1 or {n} numbers, got {len(xs)}")
        return xs

    def vec3(self, el):
        if el.get("value") is not None:
            xs = self.numbers(el, n=3)
            return xs * 3 if len(xs) == 1 else xs
        return [float(self.attr(el, k, "0")) for k in "xyz"]

    def run(self):
        text = read_text_file(self.path, MAX_SCENE_BYTES, "scene file")
        try:
            root = ET.fromstring(text)
        except ET.ParseError as e:
            raise SceneError(self.path, None, f"not valid XML: {e}") from None
        if root.tag != "scene":
            self.fail(root, "the root element must be <scene>")
        camera, polygons, order = None, [], []
        for el in self.expand(root):
            if el.tag == "default":
                self.defaults[self.attr(el, "name")] = self.attr(el, "value")
            elif el.tag in _IGNORED_XML:
                self.notes.append(f"<{el.tag} type={el.get('type')!r}> ignored: {_IGNORED_XML[el.tag]}")
            elif el.tag == "bsdf":
                ident = el.get("id")
                if ident is None:
                    self.fail(el, "a top-level BSDF needs an id")
                _, refl, back = self.bsdf(el)
                self.bsdfs[ident] = (refl, back)
                order.append(ident)
            elif el.tag == "sensor":
                if camera is not None:
                    self.fail(el, "a second sensor (one camera per scene)")
                camera = self.sensor(el)
            elif el.tag == "shape":
                polygons.append(self.shape(el, len(polygons)))
            elif el.tag == "emitter" and el.get("type") == "area" and el.get("id") is not None:
                self.emitters[el.get("id")] = self.area_emitter(el)  # for the shapes that refer to it
            elif el.tag == "emitter":
                self.fail(el, f"emitter {el.get('type')!r} is not supported: light comes from area emitters on "
                              "shapes only")
            else:
                self.fail(el, f"<{el.tag}> is not read (shapes, diffuse BSDFs, area emitters, a perspective "
                              "sensor)")
        if camera is None:
            self.fail(root, "no <sensor>: the scene needs a camera")
        return self.assemble(camera, polygons, order)

    def expand(self, root, depth=0):
        """The elements of ``root`` with each ``<include filename=...>`` replaced by the elements of
        the scene file it names (relative to this file's folder, as Mitsuba resolves it)."""
        for el in root:
            if el.tag != "include":
                yield el
                continue
            if depth >= 8:
                self.fail(el, "includes nest more than 8 deep")
            name = self.attr(el, "filename")
            f, data = read_near(self.path, name, self.allow_outside, f"included file {name!r}", MAX_SCENE_BYTES)
            try:
                sub = ET.fromstring(decode_text(data))
            except ET.ParseError as e:
                self.fail(el, f"{f} is not valid XML: {e}")
            if sub.tag != "scene":
                self.fail(el, f"{f}: the root element must be <scene>")
            self.notes.append(f"<include> {name}: its elements read in place")
            yield from self.expand(sub, depth + 1)

    def area_emitter(self, el):
        rad = [x for x in el if x.get("name") == "radiance"]
        if len(rad) != 1 or len(el) != 1:
            self.fail(el, "an area emitter is read with one property, 'radiance'")
        return self.rgb(rad[0])

    def assemble(self, camera, shapes, order):
        """Materials (one per BSDF and radiance: a BSDF used with two radiances makes two) and
        polygons (a two-sided BSDF gives each a back-facing twin that does not emit)."""
        zero = (0.0, 0.0, 0.0)
        used = {}  # bsdf id -> radiances in the order of first use
        refl = {}
        for _, (bid, r), radiance, _, back in shapes:
            refl[bid] = r
            rs = used.setdefault(bid, [])
            if tuple(radiance) not in rs:
                rs.append(tuple(radiance))
            if back is not None:  # the back of a two-sided BSDF does not emit
                bb = back[0] or bid
                refl.setdefault(bb, back[1])
                if zero not in used.setdefault(bb, []):
                    used[bb].append(zero)
        names, materials = {}, {}
        for bid in order + [b for b in used if b not in order]:
            m = _ID.match(bid)
            base = m.group(1) if m else bid
            rs = used.get(bid, [zero])
            rs = sorted(rs, key=lambda r: r != zero)  # stable: the non-emitting one keeps the name
            for k, rad in enumerate(rs):
                name = base if k == 0 else f"{base}.emitter{k}"
                if name in materials:
                    self.fail(None, f"two BSDFs would both be material {name!r}: give them distinct ids")
                names[bid, rad] = name
                # a top-level BSDF no shape uses keeps its own reflectance
                materials[name] = {"reflectance": list(refl[bid] if bid in refl else self.bsdfs[bid][0])}
                if any(rad):
                    materials[name]["radiance"] = list(rad)
        polys = []
        for name, (bid, _), radiance, loops, back in shapes:
            mname = names[bid, tuple(radiance)]
            for k, (outer, holes) in enumerate(loops):
                pname = name if len(loops) == 1 else f"{name}.{k}"
                sides = [(pname, mname, outer, holes)]
                if back is not None:
                    bname = back[2] if back[2] is not None and len(loops) == 1 else f"{pname}.back"
                    sides.append((bname, names[back[0] or bid, zero], outer[::-1], [h[::-1] for h in holes]))
                for pn, mn, o, hs in sides:
                    p = {"name": pn, "material": mn, "vertices": o.tolist()}
                    if hs:
                        p["holes"] = [h.tolist() for h in hs]
                    polys.append(p)
        return {"description": f"Imported from {self.path.name}.", "camera": camera, "materials": materials,
                "polygon": polys}, self.notes

    # -- elements ---------------------------------------------------------------------------------
    def rgb(self, el):
        if el.tag == "rgb":
            xs = self.numbers(el, n=3)
            return xs * 3 if len(xs) == 1 else xs
        if el.tag == "float":
            return [float(self.attr(el, "value"))] * 3
        if el.tag == "spectrum":
            text = self.attr(el, "value")
            if ":" in text:  # wavelength:value pairs; a flat one is a constant
                try:
                    xs = sorted({float(p.split(":")[1]) for p in text.replace(",", " ").split()})
                except (IndexError, ValueError):
                    self.fail(el, f"value={text!r} is not a list of wavelength:value pairs")
                if len(xs) != 1:
                    self.fail(el, "only a constant spectrum (one value, or the same value at every wavelength) "
                                  "is read: give an <rgb>")
                return xs * 3
            xs = self.numbers(el)
            if len(xs) != 1:
                self.fail(el, "only a constant spectrum (one value) is read: give an <rgb>")
            return xs * 3
        self.fail(el, f"a colour must be <rgb>, <float> or a constant <spectrum>, not <{el.tag}>")

    def bsdf(self, el):
        """``(front id or None, reflectance, back)`` of a diffuse or two-sided diffuse BSDF.

        ``back`` is None for a one-sided BSDF; for a two-sided one ``(back id or None, back
        reflectance, back surface name or None)``: Mitsuba's ``twosided`` holds one BSDF (the same on
        both sides) or two (front, back), nested or as ``<ref>``s to BSDFs defined before; the back's
        id is None when it is the front's BSDF, and its surface name is read from the two-sided BSDF's
        own id when :func:`radiosity.mitsuba_scene.export_xml` wrote it (``b00012 NAME``)."""
        t = el.get("type")
        if t == "twosided":
            inner = []
            for c in el:
                if c.tag == "bsdf":
                    _, r, back = self.bsdf(c)
                    if back is not None:
                        self.fail(c, "a two-sided BSDF inside a two-sided BSDF")
                    inner.append((None, r))
                elif c.tag == "ref":
                    bid = self.attr(c, "id")
                    if bid not in self.bsdfs:
                        self.fail(c, f"refers to {bid!r}, which is no BSDF defined before it")
                    if self.bsdfs[bid][1] is not None:
                        self.fail(c, f"refers to {bid!r}, a two-sided BSDF, inside a two-sided BSDF")
                    inner.append((bid, self.bsdfs[bid][0]))
                else:
                    self.fail(c, f"<{c.tag}> in a two-sided BSDF is not read (one or two BSDFs)")
            if len(inner) not in (1, 2):
                self.fail(el, f"a two-sided BSDF holds one BSDF (both sides) or two (front, back), not {len(inner)}")
            m = _BACK_ID.match(el.get("id") or "")
            (fid, refl), (bid, brefl) = inner[0], inner[-1]
            if len(inner) == 2 and bid is None:
                self.fail(el, "the back of a two-sided BSDF is read as a <ref> to a BSDF defined before it")
            return fid, refl, (None if len(inner) == 1 else bid, brefl, m.group(1) if m else None)
        if t != "diffuse":
            self.fail(el, f"BSDF {t!r} is not supported: the solver's surfaces are diffuse")
        refl = [0.5, 0.5, 0.5]  # Mitsuba's default
        for c in el:
            if c.get("name") == "reflectance":
                refl = self.rgb(c)
            else:
                self.fail(c, f"property {c.get('name')!r} of a diffuse BSDF is not read (a texture is not "
                             "supported: give an <rgb>)")
        return None, refl, None

    def transform(self, el):
        M = np.eye(4)
        for op in el:
            if op.tag == "translate":
                T = np.eye(4)
                T[:3, 3] = self.vec3(op)
            elif op.tag == "scale":
                sc = self.vec3(op) if op.get("value") is not None else [float(self.attr(op, k, "1")) for k in "xyz"]
                T = np.diag(sc + [1.0])
            elif op.tag == "rotate":
                axis = self.vec3(op) if op.get("value") is not None else [float(self.attr(op, k, "0")) for k in "xyz"]
                if np.linalg.norm(axis) == 0:
                    self.fail(op, "a rotation needs a non-zero axis")
                T = _rotation(axis, float(self.attr(op, "angle")))
            elif op.tag == "matrix":
                xs = self.numbers(op)
                if len(xs) == 9:
                    T = np.eye(4)
                    T[:3, :3] = np.reshape(xs, (3, 3))
                elif len(xs) == 16:
                    T = np.reshape(xs, (4, 4))
                else:
                    self.fail(op, f"a matrix needs 9 or 16 numbers, got {len(xs)}")
            elif op.tag == "lookat":
                T = lookat(*(self.point(op, k, d) for k, d in (("origin", None), ("target", None), ("up", "0 1 0"))))
            else:
                self.fail(op, f"transform <{op.tag}> is not read")
            M = T @ M
        if not np.all(np.isfinite(M)):
            self.fail(el, "non-finite transform")
        return M

    def sensor(self, el):
        if el.get("type") != "perspective":
            self.fail(el, f"sensor {el.get('type')!r} is not supported (perspective only)")
        fov, axis, M, res = None, "x", np.eye(4), [768, 576]
        for c in el:
            n = c.get("name")
            if c.tag == "transform" and n == "to_world":
                M = self.transform(c)
            elif n == "fov":
                fov = float(self.attr(c, "value"))
            elif n == "fov_axis":
                axis = self.attr(c, "value")
            elif c.tag == "film":
                res = self.film(c)
            elif c.tag == "sampler" or n in _IGNORED_PROPS:
                self.notes.append(f"sensor: <{c.tag}{f' name={n!r}' if n else ''}> ignored")
            else:
                self.fail(c, f"sensor property {n or c.tag!r} is not read (fov, fov_axis, to_world, film)")
        if fov is None:
            self.fail(el, "the sensor needs a 'fov' (focal_length is not read)")
        w, h = res
        t = math.tan(math.radians(fov) / 2)
        if axis == "y" or (axis == "smaller" and h < w) or (axis == "larger" and h > w):
            t *= w / h
        elif axis == "diagonal":
            t *= w / math.hypot(w, h)
        elif axis not in ("x", "smaller", "larger"):
            self.fail(el, f"fov_axis {axis!r} is not one of x, y, diagonal, smaller, larger")
        fov_x = fov if t == math.tan(math.radians(fov) / 2) else math.degrees(2 * math.atan(t))
        cam = {"fov": fov_x, "resolution": [int(w), int(h)]}
        tw = [c for c in el if c.tag == "transform" and c.get("name") == "to_world"]
        ops = list(tw[0]) if tw else []
        if len(ops) == 1 and ops[0].tag == "lookat":
            # a lookat as it stands (its target and up as given, not normalised)
            op = ops[0]
            cam.update({k: self.point(op, k, d) for k, d in (("origin", None), ("target", None), ("up", "0 1 0"))})
            return cam
        L = M[:3, :3]
        if np.linalg.det(L) <= 0:
            self.fail(el, "the sensor's to_world mirrors the image (negative determinant): not representable as "
                          "origin, target and up")
        origin = M[:3, 3]
        cam.update(origin=origin.tolist(), target=(origin + L[:, 2] / np.linalg.norm(L[:, 2])).tolist(),
                   up=(L[:, 1] / np.linalg.norm(L[:, 1])).tolist())
        return cam

    def point(self, el, key, default):
        xs = [float(x) for x in self.attr(el, key, default).replace(",", " ").split()]
        if len(xs) != 3:
            self.fail(el, f"{key} needs three numbers")
        return xs

    def film(self, el):
        w, h = 768, 576
        for c in el:
            n = c.get("name")
            if n == "width":
                w = int(self.attr(c, "value"))
            elif n == "height":
                h = int(self.attr(c, "value"))
            elif c.tag == "rfilter" or n in _IGNORED_PROPS:
                self.notes.append(f"film: <{c.tag}{f' name={n!r}' if n else ''}> ignored")
            else:
                self.fail(c, f"film property {n or c.tag!r} is not read (width, height)")
        return [w, h]

    def shape(self, el, index):
        t = el.get("type")
        name = el.get("id")
        name = (_ID.match(name).group(1) if _ID.match(name) else name) if name else f"{t}{index}"
        M, bsdf, radiance, flip, filename = np.eye(4), None, [0.0, 0.0, 0.0], False, None
        for c in el:
            n = c.get("name")
            if c.tag == "transform" and n == "to_world":
                M = self.transform(c)
            elif c.tag == "bsdf":
                fid, refl, back = self.bsdf(c)
                own = c.get("id") if c.get("id") is not None and not _BACK_ID.match(c.get("id")) else None
                bsdf = (fid or own or f"{name}.bsdf", refl, back)
            elif c.tag == "ref":
                bid = self.attr(c, "id")
                if bid in self.emitters:
                    radiance = self.emitters[bid]
                elif bid in self.bsdfs:
                    bsdf = (bid, *self.bsdfs[bid])
                else:
                    self.fail(c, f"refers to {bid!r}, which is no BSDF or area emitter defined before it")
            elif c.tag == "emitter":
                if c.get("type") != "area":
                    self.fail(c, f"emitter {c.get('type')!r} on a shape is not supported (area only)")
                radiance = self.area_emitter(c)
            elif n == "filename" and t in ("obj", "ply"):
                filename = self.attr(c, "value")
            elif n == "flip_normals":
                flip = self.attr(c, "value") == "true"
            elif n == "face_normals":
                pass  # the solver's polygons are flat
            else:
                self.fail(c, f"shape property {n or c.tag!r} is not read")
        if bsdf is None:
            bsdf = ("default", [0.5, 0.5, 0.5], None)
            self.bsdfs.setdefault("default", ([0.5, 0.5, 0.5], None))
            self.notes.append(f"shape {name!r}: no BSDF, so Mitsuba's default (diffuse 0.5)")
        if t == "rectangle":
            loops = [(np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]), [])]
        elif t == "cube":
            loops = [(v, []) for v in box_faces([0.0, 0.0, 0.0], [2.0, 2.0, 2.0]).values()]
        elif t in ("obj", "ply"):
            if filename is None:
                self.fail(el, "needs a 'filename'")
            loops = self.mesh(el, t, filename)
        else:
            self.fail(el, f"shape {t!r} is not supported (rectangle, cube, obj, ply)")
        if not np.array_equal(M, np.eye(4)):
            det = np.linalg.det(M[:3, :3])
            if det == 0:
                self.fail(el, "singular to_world transform")
            mirror = det < 0
            if mirror and t != "rectangle":
                self.fail(el, "a mirroring to_world on a mesh or cube is not read (which side faces out is "
                              "ambiguous): mirror the mesh file instead")
            # points by M; a rectangle's normal is transformed as a normal, so under a mirror its
            # front follows the reversed winding

            def tr(p):
                q = p @ M[:3, :3].T + M[:3, 3]
                return q[::-1] if mirror else q

            loops = [(tr(o), [tr(h) for h in hs]) for o, hs in loops]
        if flip:
            loops = [(o[::-1], [h[::-1] for h in hs]) for o, hs in loops]
        bid, refl, back = bsdf
        return name, (bid, refl), radiance, loops, back

    def mesh(self, el, t, filename):
        f, data = read_near(self.path, filename, self.allow_outside, f"mesh file {filename!r}", MAX_MESH_BYTES)
        if t == "obj":
            polys, _, notes = read_obj(f, data, with_materials=False)
            self.notes += notes
            return [(p, []) for _, _, p in polys]
        import io

        import trimesh

        try:
            m = trimesh.load(io.BytesIO(data), file_type="ply", force="mesh", process=False)
        except Exception as e:  # trimesh raises many kinds
            self.fail(el, f"cannot read {f}: {type(e).__name__}: {e}")
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            self.fail(el, f"{f} has no faces")
        V = np.asarray(m.vertices, dtype=float)
        F, counts = clean_triangles(V, m.faces)
        self.notes += clean_note(f, counts)
        if not len(F):
            self.fail(el, f"{f} has no face of non-zero area")
        return triangle_polygons(V, F)
