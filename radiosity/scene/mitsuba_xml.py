"""Mitsuba 3 XML files as scene data, read with Mitsuba's own parser (``mitsuba.parser``).

Mitsuba parses the file into its scene IR without instantiating a plugin: ``<default>`` and ``$``
parameters, ``<include>``, references, vectors, transforms and colours are resolved the way
Mitsuba renders them, and what Mitsuba refuses (malformed XML, duplicate ids, broken references,
unknown elements) is refused here too, as a :class:`~radiosity.scene.files.SceneError` naming the
file, the element and Mitsuba's own reason. :func:`xml_scene` then walks the IR: ``rectangle``,
``cube``, ``obj`` and ``ply`` shapes with their ``to_world``; ``diffuse`` BSDFs (``twosided`` gives
each polygon a back-facing twin); ``area`` emitters; the ``perspective`` sensor and its film. A BSDF
that is not diffuse is refused, all of them in one error, or approximated as diffuse with a note
each (:func:`approximate_albedo`). Values stay in double precision from the file to the scene data
(the IR holds ``Color3d``, ``AffineTransform4d`` and Python floats).

Mitsuba is imported here only (about a second), when an XML file is read.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from radiosity.scene.facets import clean_note, clean_triangles, triangle_polygons
from radiosity.scene.files import MAX_MESH_BYTES, MAX_SCENE_BYTES, SceneError, box_faces, read_bytes_file, read_near
from radiosity.scene.obj import read_obj

#: the first Mitsuba release with ``mitsuba.parser`` (3.7.0: the new parser and scene IR)
MIN_MITSUBA = "3.7.0"
#: top-level elements with no meaning for the solver: accepted with a note
_IGNORED_XML = {"integrator": "the solver computes the light transport itself",
                "sampler": "the renderer's own sampling is used",
                "rfilter": "the renderer's own pixel filter is used"}
#: film and sensor properties with no meaning for the solver's images
_IGNORED_PROPS = {"near_clip", "far_clip", "pixel_format", "component_format", "file_format", "banner",
                  "sample_border", "high_quality_edges", "shutter_open", "shutter_close",
                  "focus_distance"}  # a pinhole camera: the focus distance does not change its image
#: the element of each of Mitsuba's object types
_TAGS = {"Scene": "scene", "Sensor": "sensor", "Film": "film", "Emitter": "emitter", "Sampler": "sampler",
         "Shape": "shape", "Texture": "texture", "Volume": "volume", "Medium": "medium", "BSDF": "bsdf",
         "Integrator": "integrator", "PhaseFunction": "phase", "ReconstructionFilter": "rfilter"}
_ID = re.compile(r"^[sm]\d{5} (.+)$", re.S)
#: the id of an exported two-sided BSDF: the back surface's index and exact name
_BACK_ID = re.compile(r"^b\d{5} (.+)$", re.S)
#: BSDFs approximated as diffuse (``approximate_materials``): the colour parameter taken as the
#: albedo and Mitsuba's default for it
_COLOUR_PARAM = {"plastic": ("diffuse_reflectance", 0.5), "roughplastic": ("diffuse_reflectance", 0.5),
                 "principled": ("base_color", 0.5), "principledthin": ("base_color", 0.5),
                 "conductor": ("specular_reflectance", 1.0), "roughconductor": ("specular_reflectance", 1.0)}
_TRANSMISSIVE = {"dielectric", "roughdielectric", "thindielectric"}
_MITSUBA_ERROR = re.compile(r"Error while loading (.+?) \(line (\d+), col (\d+)\): ")
_SOURCE_TAG = re.compile(r"\[[A-Za-z_]+\.cpp:\d+\] ")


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


def horizontal_fov(fov, axis, width, height):
    """The horizontal field of view (degrees) of Mitsuba's ``fov`` along ``fov_axis``, or None for an
    axis Mitsuba does not have."""
    t = math.tan(math.radians(fov) / 2)
    w, h = width, height
    if axis == "y" or (axis == "smaller" and h < w) or (axis == "larger" and h > w):
        t *= w / h
    elif axis == "diagonal":
        t *= w / math.hypot(w, h)
    elif axis not in ("x", "smaller", "larger"):
        return None
    return fov if t == math.tan(math.radians(fov) / 2) else math.degrees(2 * math.atan(t))


def conductor_f0(eta, k):
    """A conductor's reflectance at normal incidence, per channel: ``((n-1)^2 + k^2) / ((n+1)^2 + k^2)``."""
    n, k = np.asarray(eta, dtype=float), np.asarray(k, dtype=float)
    return ((n - 1) ** 2 + k ** 2) / ((n + 1) ** 2 + k ** 2)


def _elements(data):
    """Every start tag of an XML document's bytes, in order: ``(byte index of its '<', line, column
    of its '<' (from 0), tag, attributes, index of its parent or -1)``; up to where it is malformed."""
    from xml.parsers import expat

    out, stack = [], [-1]
    p = expat.ParserCreate()

    def start(tag, attrs):
        out.append((p.CurrentByteIndex, p.CurrentLineNumber, p.CurrentColumnNumber, tag, attrs, stack[-1]))
        stack.append(len(out) - 1)

    def end(tag):
        stack.pop()

    p.StartElementHandler, p.EndElementHandler = start, end
    try:
        p.Parse(data, True)
    except expat.ExpatError:
        pass
    return out


def _describe(tag, attrs):
    """``<tag name=... type=... id=...>`` of an element, its identifying attributes only."""
    keys = [k for k in ("name", "type", "id") if k in attrs]
    return f"<{tag}" + "".join(f" {k}={attrs[k]!r}" for k in keys) + ">"


def _lookat_attributes(data, offset):
    """The attributes of the one ``<lookat>`` in the ``to_world`` of the element whose name starts
    at byte ``offset`` (a node's offset in Mitsuba's IR), or None."""
    els = _elements(data)
    at = [i for i, e in enumerate(els) if e[0] == offset - 1]
    if not at:
        return None
    tw = [i for i, e in enumerate(els) if e[5] == at[0] and e[3] == "transform" and e[4].get("name") == "to_world"]
    ops = [e for e in els if tw and e[5] == tw[0]]
    return ops[0][4] if len(tw) == 1 and len(ops) == 1 and ops[0][3] == "lookat" else None


def _mitsuba():
    """``(mitsuba, mitsuba.parser, ParserConfig)``, the types of the IR's values registered (by
    importing a scalar variant's module; the process's variant is left as it is)."""
    import importlib

    from radiosity.runtime.backend import configure_llvm

    configure_llvm()  # before Dr.Jit is first imported
    import mitsuba as mi

    try:
        import mitsuba.parser as mp
    except ImportError:
        raise SceneError("mitsuba", None, f"Mitsuba {mi.__version__} has no mitsuba.parser: reading Mitsuba XML "
                                          f"needs Mitsuba {MIN_MITSUBA} or newer") from None
    variants = mi.variants()
    variant = "scalar_rgb" if "scalar_rgb" in variants else variants[0]
    importlib.import_module(f"mitsuba.{variant}")
    return mi, mp, mp.ParserConfig(variant)


def xml_scene(path, allow_outside, approximate=False):
    """The scene data and notes of a Mitsuba XML file (see :func:`radiosity.scene.importer.import_scene`)."""
    return _XmlImport(Path(path), allow_outside, approximate).run()


class _XmlImport:
    def __init__(self, path, allow_outside, approximate):
        self.path, self.allow_outside, self.approximate = path, allow_outside, approximate
        self.notes = []
        self.bsdfs = {}  # id -> (reflectance, back: None or (back id, back reflectance, back name))
        self.emitters = {}  # id -> radiance of a top-level area emitter
        self.albedo_of = {}  # node index -> albedo of a BSDF approximated as diffuse
        self.texture_mean = {}  # node index -> mean linear colour of a bitmap texture

    # -- the IR --------------------------------------------------------------------------------
    def parse(self):
        read_bytes_file(self.path, MAX_SCENE_BYTES, "scene file")  # the size limit and a clear error first
        self.mi, mp, cfg = _mitsuba()
        self.mp, self.cfg = mp, cfg
        try:
            st = mp.parse_file(cfg, str(self.path))
            mp.transform_upgrade(cfg, st)
            mp.transform_resolve_references(cfg, st)
        except RuntimeError as e:
            raise self.mitsuba_error(str(e)) from None
        self.st, self.nodes = st, list(st.nodes)
        self.index = {id(n): i for i, n in enumerate(self.nodes)}  # the children below are these objects
        self.files = [Path(str(f)) for f in st.files]
        base = self.path.parent.resolve()
        for f in self.files[1:]:
            if not self.allow_outside and not f.resolve().is_relative_to(base):
                raise SceneError(self.path, "<include>", f"{f} lies outside the file's folder {base}; pass "
                                 "--allow-outside-files (or set RADIOSITY_ALLOW_OUTSIDE_FILES=1)")
            read_bytes_file(f, MAX_SCENE_BYTES, "included file")
            self.notes.append(f"<include> {f.name}: its elements read in place")

    def mitsuba_error(self, message):
        """A :class:`SceneError` of Mitsuba's parser error: the file (the innermost where includes
        nest), the element at the line and column Mitsuba names, and Mitsuba's reason."""
        found = list(_MITSUBA_ERROR.finditer(message))
        if not found:
            text = _SOURCE_TAG.sub("", message).strip()
            if "Parsing of XML file" in text:
                text = "not valid XML: " + text.split(" failed: ", 1)[-1]
            return SceneError(self.path, None, text)
        m = found[-1]
        # an unnamed child's property name in the IR (_arg_3) means nothing in the file
        problem = re.sub(r' in property "_arg_\d+"', "", _SOURCE_TAG.sub("", message[m.end():]).strip())
        fname, line, col = m.group(1), int(m.group(2)), int(m.group(3))
        f = Path(fname)  # as Mitsuba opened it: the path it was given, or an include's absolute path
        where = f"line {line}, col {col}"
        try:
            el = [e for e in _elements(read_bytes_file(f, MAX_SCENE_BYTES, "scene file"))
                  if e[1] == line and e[2] == col - 2]
        except SceneError:
            el = []
        if el:
            where = f"{_describe(el[0][3], el[0][4])} ({where})"
        if f.resolve() != self.path.resolve():
            where = f"{fname}: {where}"
        return SceneError(self.path, where, problem)

    def where(self, node, prop=None):
        """The element of ``node`` (and its property ``prop``) and where it is in its file."""
        pr = node.props
        tag = _TAGS.get(node.type.name, node.type.name.lower())
        ident = pr.id()
        loc = self.mp.file_location(self.st, node)
        loc = loc[loc.find("(") + 1:-1] if node.file_index == 0 and "(" in loc else loc
        s = f"<{tag} type={pr.plugin_name()!r}{f' id={ident!r}' if ident else ''}> ({loc})"
        return s if prop is None else f"{s}: property {prop!r}"

    def fail(self, node, problem, prop=None):
        raise SceneError(self.path, None if node is None else self.where(node, prop), problem)

    def children(self, node):
        """``[(key, child node)]`` of the objects ``node`` holds or refers to, in the file's order."""
        pr, ref = node.props, self.mi.Properties.Type.ResolvedReference
        return [(k, self.nodes[pr[k].index()]) for k in pr.keys() if pr.type(k) == ref]

    def values(self, node):
        """``{key: type}`` of ``node``'s plain properties (numbers, strings, colours, transforms)."""
        pr = node.props
        return {k: pr.type(k) for k in pr.keys() if pr.type(k) != self.mi.Properties.Type.ResolvedReference}

    def kind(self, node):
        return node.type.name

    def matrix(self, node, key):
        M = np.array(node.props[key].matrix, dtype=np.float64)
        if not np.all(np.isfinite(M)):
            self.fail(node, "non-finite transform", key)
        return M

    def colour(self, node, key, default=None):
        """A colour property as three floats: ``<rgb>``, ``<float>``, a constant ``<spectrum>``, or
        (approximated) a ``bitmap`` texture's mean linear colour."""
        pr, T = node.props, self.mi.Properties.Type
        if key not in pr.keys():
            return [float(default)] * 3
        t = pr.type(key)
        if t == T.Color:
            return [float(x) for x in pr[key]]
        if t in (T.Float, T.Integer):
            return [float(pr[key])] * 3
        if t == T.Spectrum:
            sp = pr[key]
            if sp.is_uniform():  # <spectrum value="0.5">
                return [float(sp.values[0])] * 3
            # wavelength:value pairs become the RGB that Mitsuba's RGB variants render: an emitter's
            # radiance unbounded against equal energy, a reflectance bounded and against D65
            import importlib

            emitter = self.kind(node) == "Emitter"
            m = importlib.import_module(f"mitsuba.{self.cfg.variant}")
            rgb = [float(x) for x in m.spectrum_list_to_srgb(list(sp.wavelengths), list(sp.values),
                                                             not emitter, not emitter)]
            self.notes.append(f"{self.where(node)}: the spectrum {key!r} ({len(sp.values)} wavelengths) read as "
                              f"RGB {', '.join(f'{x:.4g}' for x in rgb)}, as Mitsuba's RGB variants convert it")
            return rgb
        if t == T.ResolvedReference:
            tex = self.nodes[pr[key].index()]
            if self.kind(tex) == "Texture" and tex.props.plugin_name() == "bitmap":
                return self.bitmap_mean(tex)
            self.fail(node, f"a {tex.props.plugin_name()!r} {self.kind(tex).lower()} is not read as a colour "
                            "(an <rgb>, a constant <spectrum>, or with --approximate-materials a bitmap)", key)
        self.fail(node, f"a colour must be <rgb>, <float> or a constant <spectrum>, not a {t.name}", key)

    def bitmap_mean(self, tex):
        """The mean linear RGB of a ``bitmap`` texture's image (8-bit and 16-bit images are sRGB
        unless the texture is ``raw``, as Mitsuba reads them)."""
        i = self.index[id(tex)]
        if i in self.texture_mean:
            return self.texture_mean[i]
        from mitsuba.mitsuba_ext import Bitmap, Struct  # variant-independent image I/O

        if "filename" not in tex.props.keys():
            self.fail(tex, "a bitmap texture needs a 'filename'")
        name = tex.props["filename"]
        f, _ = read_near(self.path, name, self.allow_outside, f"texture {name!r}", MAX_MESH_BYTES)
        try:
            b = Bitmap(str(f))
            if "raw" in tex.props.keys() and tex.props["raw"]:
                b.set_srgb_gamma(False)
            img = np.array(b.convert(Bitmap.PixelFormat.RGB, Struct.Type.Float64, srgb_gamma=False), dtype=np.float64)
        except RuntimeError as e:
            self.fail(tex, f"cannot read {f}: {_SOURCE_TAG.sub('', str(e))}")
        self.texture_mean[i] = [float(v) for v in img.reshape(-1, 3).mean(axis=0)]
        return self.texture_mean[i]

    # -- the scene -----------------------------------------------------------------------------
    def run(self):
        self.parse()
        root = self.nodes[0]
        self.top = {self.index[id(c)] for _, c in self.children(root)}
        self.check_materials()
        camera, polygons, order = None, [], []
        for _, node in self.children(root):
            k, t = self.kind(node), node.props.plugin_name()
            tag = _TAGS.get(k, k.lower())
            if tag in _IGNORED_XML:
                self.notes.append(f"<{tag} type={t!r}> ignored: {_IGNORED_XML[tag]}")
            elif k == "BSDF":
                ident = node.props.id()
                if not ident:
                    self.fail(node, "a top-level BSDF needs an id")
                _, refl, back = self.bsdf(node)
                self.bsdfs[ident] = (refl, back)
                order.append(ident)
            elif k == "Sensor":
                if camera is not None:
                    self.fail(node, "a second sensor (one camera per scene)")
                camera = self.sensor(node)
            elif k == "Shape":
                polygons.append(self.shape(node, len(polygons)))
            elif k == "Emitter" and t == "area" and node.props.id():
                self.emitters[node.props.id()] = self.area_emitter(node)  # for the shapes that refer to it
            elif k == "Emitter":
                self.fail(node, f"emitter {t!r} is not supported: light comes from area emitters on shapes only")
            elif k == "Texture":
                pass  # read where a BSDF uses it
            else:
                self.fail(node, f"<{tag}> is not read (shapes, diffuse BSDFs, area emitters, a perspective sensor)")
        if camera is None:
            self.fail(root, "no <sensor>: the scene needs a camera")
        return self.assemble(camera, polygons, order)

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

    def check_materials(self):
        """Refuse every BSDF the solver cannot represent in one error (or, ``approximate``, the ones
        with no diffuse approximation), naming each; approximate the others with a note each."""
        refused, impossible = [], []
        for i, node in enumerate(self.nodes):
            if self.kind(node) != "BSDF":
                continue
            t, pr = node.props.plugin_name(), node.props
            label = f"{pr.id()!r} ({t})" if pr.id() else f"an unnamed {t} ({self.where(node)})"
            textured = t == "diffuse" and "reflectance" in pr.keys() and \
                pr.type("reflectance") == self.mi.Properties.Type.ResolvedReference
            if t == "twosided" or (t == "diffuse" and not textured):
                continue
            refused.append(label + (": a textured diffuse" if textured else ""))
            if not self.approximate:
                continue
            why = self.no_approximation(node)
            if why:
                impossible.append(f"{label}: {why}")
                continue
            self.albedo_of[i], note = approximate_albedo(self, node)
            self.notes.append(f"BSDF {label} approximated as diffuse: {note}")
        if refused and not self.approximate:
            raise SceneError(self.path, None, f"{len(refused)} BSDF(s) the solver cannot represent (its surfaces are "
                                              "diffuse): " + "; ".join(refused) + ". Import with `radiosity import "
                                              "FILE --approximate-materials --out SCENE.toml` to approximate them "
                                              "as diffuse")
        if impossible:
            raise SceneError(self.path, None, f"{len(impossible)} BSDF(s) with no diffuse approximation: "
                                              + "; ".join(impossible))

    def no_approximation(self, node):
        """Why a BSDF has no diffuse approximation, or None."""
        t, pr = node.props.plugin_name(), node.props
        if t in _TRANSMISSIVE:
            return ("it transmits light, and an opaque diffuse surface of any albedo would block what passes "
                    "through it: remove the shape or give it a diffuse BSDF")
        if t not in _COLOUR_PARAM and t != "diffuse":
            return "no colour parameter the importer reads as an albedo"
        if t in ("conductor", "roughconductor") and "material" in pr.keys() and pr["material"] != "none":
            return (f"its colour comes from the spectral data of material preset {pr['material']!r}, which the "
                    "importer does not evaluate: give eta and k as <rgb>")
        return None

    def area_emitter(self, node):
        if set(node.props.keys()) != {"radiance"}:
            self.fail(node, "an area emitter is read with one property, 'radiance'")
        return self.colour(node, "radiance")

    def bsdf(self, node):
        """``(front id or None, reflectance, back)`` of a diffuse or two-sided BSDF (or one approximated
        as diffuse).

        ``back`` is None for a one-sided BSDF; for a two-sided one ``(back id or None, back
        reflectance, back surface name or None)``: Mitsuba's ``twosided`` holds one BSDF (the same on
        both sides) or two (front, back), nested or as ``<ref>``s to top-level BSDFs; the back's id is
        None when it is the front's BSDF, and its surface name is read from the two-sided BSDF's own
        id when :func:`radiosity.scene.mitsuba_scene.export_xml` wrote it (``b00012 NAME``)."""
        t = node.props.plugin_name()
        if t == "twosided":
            if self.values(node):
                self.fail(node, f"property {next(iter(self.values(node)))!r} of a two-sided BSDF is not read")
            inner = []
            for _, c in self.children(node):
                if self.kind(c) != "BSDF":
                    self.fail(node, f"a {self.kind(c).lower()} in a two-sided BSDF is not read (one or two BSDFs)")
                _, r, back = self.bsdf(c)
                if back is not None:
                    self.fail(c, "a two-sided BSDF inside a two-sided BSDF")
                inner.append((c.props.id() if self.index[id(c)] in self.top else None, r))
            if len(inner) not in (1, 2):
                self.fail(node, f"a two-sided BSDF holds one BSDF (both sides) or two (front, back), not {len(inner)}")
            m = _BACK_ID.match(node.props.id() or "")
            (fid, refl), (bid, brefl) = inner[0], inner[-1]
            if len(inner) == 2 and bid is None:
                self.fail(node, "the back of a two-sided BSDF is read as a <ref> to a top-level BSDF (its id names "
                                "the back's material)")
            return fid, refl, (None if len(inner) == 1 else bid, brefl, m.group(1) if m else None)
        i = self.index[id(node)]
        if i in self.albedo_of:
            return None, self.albedo_of[i], None
        for k in self.values(node):
            if k != "reflectance":
                self.fail(node, "not read on a diffuse BSDF", k)
        return None, self.colour(node, "reflectance", 0.5), None

    def sensor(self, node):
        if node.props.plugin_name() != "perspective":
            self.fail(node, f"sensor {node.props.plugin_name()!r} is not supported (perspective only)")
        pr, vals = node.props, self.values(node)
        fov, axis, M, res = None, "x", np.eye(4), [768, 576]
        for k in vals:
            if k == "to_world":
                M = self.matrix(node, k)
            elif k == "fov":
                fov = float(pr[k])
            elif k == "fov_axis":
                axis = pr[k]
            elif k in _IGNORED_PROPS:
                self.notes.append(f"sensor: {k!r} ignored")
            else:
                self.fail(node, f"sensor property {k!r} is not read (fov, fov_axis, to_world, film)")
        for _, c in self.children(node):
            if self.kind(c) == "Film":
                res = self.film(c)
            elif self.kind(c) == "Sampler":
                self.notes.append(f"sensor: <sampler type={c.props.plugin_name()!r}> ignored")
            else:
                self.fail(c, "not read in a sensor (a film, a sampler)")
        if fov is None:
            self.fail(node, "the sensor needs a 'fov' (focal_length is not read)")
        w, h = res
        fov_x = horizontal_fov(fov, axis, w, h)
        if fov_x is None:
            self.fail(node, f"fov_axis {axis!r} is not one of x, y, diagonal, smaller, larger")
        cam = {"fov": fov_x, "resolution": [int(w), int(h)]}
        # The IR holds the sensor's to_world as a matrix, but the scene's camera keeps the lookat's
        # origin, target and up as given (the target's distance and an up that is not orthogonal to
        # the view are not in the matrix, and the scene hash depends on them). So the one <lookat>
        # of a to_world is read from the file at the sensor's location in the IR, and used where it
        # gives Mitsuba's matrix (to rounding): a lookat whose attributes hold $parameters, or any
        # other transform, is read from the matrix.
        data = read_bytes_file(self.files[node.file_index], MAX_SCENE_BYTES, "scene file")
        attrs = _lookat_attributes(data, node.offset)
        if attrs is not None and "to_world" in vals:
            try:
                o, t, u = ([float(x) for x in attrs.get(k, d).replace(",", " ").split()]
                           for k, d in (("origin", ""), ("target", ""), ("up", "0 1 0")))
                L = lookat(o, t, u) if len(o) == len(t) == len(u) == 3 else None
            except ValueError:
                L = None
            scale = max(1.0, float(np.abs(M).max()))
            if L is not None and np.all(np.abs(L - M) <= 1e-12 * scale):
                cam.update(origin=o, target=t, up=u)
                return cam
        R = M[:3, :3]
        if np.linalg.det(R) <= 0:
            self.fail(node, "the sensor's to_world mirrors the image (negative determinant): not representable as "
                            "origin, target and up")
        origin = M[:3, 3]
        cam.update(origin=origin.tolist(), target=(origin + R[:, 2] / np.linalg.norm(R[:, 2])).tolist(),
                   up=(R[:, 1] / np.linalg.norm(R[:, 1])).tolist())
        return cam

    def film(self, node):
        w, h = 768, 576
        for k in self.values(node):
            if k == "width":
                w = int(node.props[k])
            elif k == "height":
                h = int(node.props[k])
            elif k in _IGNORED_PROPS:
                self.notes.append(f"film: {k!r} ignored")
            else:
                self.fail(node, f"film property {k!r} is not read (width, height)")
        for _, c in self.children(node):
            if self.kind(c) != "ReconstructionFilter":
                self.fail(c, "not read in a film (an rfilter)")
            self.notes.append(f"film: <rfilter type={c.props.plugin_name()!r}> ignored")
        return [w, h]

    def shape(self, node, index):
        pr, t = node.props, node.props.plugin_name()
        name = pr.id()
        name = (_ID.match(name).group(1) if _ID.match(name) else name) if name else f"{t}{index}"
        M, bsdf, radiance, flip, filename = np.eye(4), None, [0.0, 0.0, 0.0], False, None
        for k in self.values(node):
            if k == "to_world":
                M = self.matrix(node, k)
            elif k == "filename" and t in ("obj", "ply"):
                filename = pr[k]
            elif k == "flip_normals":
                flip = bool(pr[k])
            elif k == "face_normals":
                pass  # the solver's polygons are flat
            else:
                self.fail(node, f"shape property {k!r} is not read")
        for _, c in self.children(node):
            if self.kind(c) == "BSDF":
                if self.index[id(c)] in self.top:  # a <ref> to a top-level BSDF: its id names the material
                    bsdf = (c.props.id(), *self.bsdfs[c.props.id()]) if c.props.id() in self.bsdfs else \
                        (c.props.id(), *self.bsdf(c)[1:])
                else:
                    fid, refl, back = self.bsdf(c)
                    own = c.props.id() if c.props.id() and not _BACK_ID.match(c.props.id()) else None
                    bsdf = (fid or own or f"{name}.bsdf", refl, back)
            elif self.kind(c) == "Emitter":
                if c.props.plugin_name() != "area":
                    self.fail(c, f"emitter {c.props.plugin_name()!r} on a shape is not supported (area only)")
                radiance = self.emitters.get(c.props.id()) or self.area_emitter(c)
            else:
                self.fail(c, f"a {self.kind(c).lower()} on a shape is not read (a BSDF, an area emitter)")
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
                self.fail(node, "needs a 'filename'")
            loops = self.mesh(node, t, filename)
        else:
            self.fail(node, f"shape {t!r} is not supported (rectangle, cube, obj, ply)")
        if not np.array_equal(M, np.eye(4)):
            det = np.linalg.det(M[:3, :3])
            if det == 0:
                self.fail(node, "singular to_world transform")
            mirror = det < 0
            if mirror and t != "rectangle":
                self.fail(node, "a mirroring to_world on a mesh or cube is not read (which side faces out is "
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

    def mesh(self, node, t, filename):
        """Polygons of a mesh file, resolved from the main file's folder (as Mitsuba resolves it)."""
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
            self.fail(node, f"cannot read {f}: {type(e).__name__}: {e}")
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            self.fail(node, f"{f} has no faces")
        V = np.asarray(m.vertices, dtype=float)
        F, counts = clean_triangles(V, m.faces)
        self.notes += clean_note(f, counts)
        if not len(F):
            self.fail(node, f"{f} has no face of non-zero area")
        return triangle_polygons(V, F)


def approximate_albedo(imp, node):
    """``(albedo, note)`` of a BSDF approximated as diffuse (``--approximate-materials``).

    A textured ``diffuse`` takes its texture's mean linear colour; ``plastic`` and ``roughplastic``
    their ``diffuse_reflectance`` (the specular coat left out); ``principled`` its ``base_color``;
    ``conductor`` and ``roughconductor`` their ``specular_reflectance`` times the Fresnel reflectance
    at normal incidence of their ``eta`` and ``k`` (Mitsuba's default, no preset, is a perfect
    mirror: 1). The other properties (roughness, indices of refraction, ...) are named in the note.
    A dielectric has no approximation (:meth:`_XmlImport.no_approximation`): a glass pane or a
    window as an opaque diffuse surface would block the light it lets through. An albedo of 1 or
    more is an error (a perfect mirror has no diffuse counterpart the solver converges on)."""
    t, pr = node.props.plugin_name(), node.props
    key, default = _COLOUR_PARAM.get(t, ("reflectance", 0.5))
    albedo = imp.colour(node, key, default)
    how = f"{key} {_fmt3(albedo)}" if key in pr.keys() else f"{key} {default:g} (Mitsuba's default)"
    if key in pr.keys() and pr.type(key) == imp.mi.Properties.Type.ResolvedReference:
        how = f"its {key} texture's mean linear colour {_fmt3(albedo)} ({imp.nodes[pr[key].index()].props['filename']})"
    if t in ("conductor", "roughconductor"):
        eta = imp.colour(node, "eta", 0.0)
        k = imp.colour(node, "k", 1.0)
        f0 = conductor_f0(eta, k)
        albedo = [float(a * f) for a, f in zip(albedo, f0)]
        how += f" times its Fresnel reflectance at normal incidence {_fmt3(f0)} (eta {_fmt3(eta)}, k {_fmt3(k)})"
    if max(albedo) >= 1:
        imp.fail(node, f"approximated as diffuse it has albedo {_fmt3(albedo)}, and the solver needs a reflectance "
                       f"below 1: give {key} below 1")
    rest = sorted(k for k in pr.keys() if k not in (key, "eta", "k", "material"))
    return albedo, how + (f"; {', '.join(repr(k) for k in rest)} ignored" if rest else "")


def _fmt3(v):
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
