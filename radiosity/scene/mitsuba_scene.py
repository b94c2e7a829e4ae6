"""A :class:`~radiosity.scene.model.Scene` as Mitsuba objects: one camera, one film, for every image.

The path-traced references, the rendering of radiosity solutions and the
shadow-ray scene all come from here, so every image of a scene is
pixel-aligned with every other: the same ``perspective`` sensor, the same
``hdrfilm`` and the same ``box`` pixel filter.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from radiosity.io.files import atomic_path, write_ply
from radiosity.runtime.interrupts import native

FILTER = "box"
NEAR_FRACTION = 1e-6  # near clip plane as a fraction of the far one


def surface_triangles(scene):
    """Triangle meshes of the scene's surfaces.

    Returns
    -------
    list of (name, vertices (n, 3) float, faces (m, 3) int)
    """
    return [(s.name, *s.triangles()) for s in scene.surfaces]


def lifted_triangles(scene):
    """The surfaces' triangles in one mesh, each lifted off its surface along its normal by the ray
    offset (so that the two sides of a two-sided surface stay apart), ``-> vertices (n, 3),
    faces (m, 3) int, owner (m,) int`` (each face's surface index)."""
    from radiosity.geometry.tolerances import tol

    lift = tol.ray_offset * scene.diagonal
    verts, faces, owner, base = [], [], [], 0
    for k, s in enumerate(scene.surfaces):
        v, f = s.triangles()
        verts.append(v + lift * s.normal)
        faces.append(f + base)
        owner.append(np.full(len(f), k, np.int64))
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces), np.concatenate(owner)


def clip_planes(camera, points):
    """Near and far clip distances that keep every point in view, in the scene's own units.

    Parameters
    ----------
    points : (n, 3) float
        The scene's vertices (or its bounding box's corners).

    Returns
    -------
    (near, far) float: ``far`` 1 % beyond the farthest point, ``near`` ``NEAR_FRACTION`` of it
    (Mitsuba's defaults, 0.01 and 10,000, would cut a scene in millimetres or in kilometres).
    """
    far = 1.01 * float(np.max(np.linalg.norm(np.asarray(points, dtype=float) - camera.origin, axis=1)))
    return far * NEAR_FRACTION, far


def _vertices(scene):
    return np.concatenate([s.outer for s in scene.surfaces])


#: the pixel sampler of a shown solution (:func:`display_sampler`). Such a render only averages
#: the radiance over each pixel's area, and its error is that of the area estimate where an edge
#: crosses the pixel: correlated multi-jittered samples (Kensler 2013) cut it well below
#: independent ones at the same count (the Vega room's penumbra relMSE of ``exact-dm``: 5.4e-5
#: against 8.8e-5 at 16 samples per pixel; see docs/reconstruction.md).
DISPLAY_SAMPLER = "multijitter"


def display_sampler(spp):
    """The sampler plugin of a shown solution at ``spp`` samples per pixel: :data:`DISPLAY_SAMPLER`
    where it takes exactly that count (an ``a x b`` grid, ``a = isqrt(spp)``; Mitsuba rounds any
    other count up), else ``independent``."""
    a = math.isqrt(max(int(spp), 1))
    return DISPLAY_SAMPLER if a * -(-int(spp) // a) == int(spp) else "independent"


def sensor_dict(mi, camera, spp, resolution=None, points=None, sampler="independent", crop=None):
    """The scene camera as a Mitsuba ``perspective`` sensor dictionary.

    ``points`` (``(n, 3)``, the geometry in view) sets the clip planes (:func:`clip_planes`).
    ``sampler``: the Mitsuba sampler plugin (``independent`` for path tracing, whose estimates
    must be independent from pass to pass; see :data:`DISPLAY_SAMPLER`). ``crop``: ``(x, y,
    width, height)`` in pixels, a window of the film to render alone.
    """
    w, h = resolution or camera.resolution
    clip = {}
    if points is not None:
        near, far = clip_planes(camera, points)
        clip = {"near_clip": near, "far_clip": far}
    film = {"type": "hdrfilm", "width": int(w), "height": int(h), "rfilter": {"type": FILTER}, "pixel_format": "rgb"}
    if crop is not None:
        film.update(crop_offset_x=int(crop[0]), crop_offset_y=int(crop[1]), crop_width=int(crop[2]),
                    crop_height=int(crop[3]))
    return {
        "type": "perspective",
        "fov": float(camera.fov),
        "fov_axis": "x",
        **clip,
        "to_world": mi.ScalarTransform4f().look_at(origin=camera.origin.tolist(), target=camera.target.tolist(),
                                                   up=camera.up.tolist()),
        "film": film,
        "sampler": {"type": sampler, "sample_count": int(spp)},
    }


def triangle_mesh(mi, name, vertices, faces, *, bsdf, emitter=None, attributes=None):
    """A Mitsuba mesh built from arrays (flat shading, face normals).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
    attributes : dict of name -> (n, 3) or (m, 3) float, optional
        ``vertex_*`` or ``face_*`` mesh attributes (e.g. ``vertex_color``).
    """
    with native():  # every call into Mitsuba runs as a native section (radiosity.runtime.interrupts)
        props = mi.Properties()
        props["bsdf"] = bsdf
        if emitter is not None:
            props["emitter"] = emitter
        props["face_normals"] = True
        mesh = mi.Mesh(name, len(vertices), len(faces), props=props, has_vertex_normals=False)
        params = mi.traverse(mesh)
        # the buffers' own types: drjit.llvm.ad.Float in a vectorised variant, drjit.scalar.ArrayXf
        # in a scalar one (where mi.Float is a Python float), which path-traces references too
        Fl, U = type(params["vertex_positions"]), type(params["faces"])
        params["vertex_positions"] = Fl(np.asarray(vertices, dtype=np.float32).ravel())
        params["faces"] = U(np.asarray(faces, dtype=np.uint32).ravel())
        for aname, values in (attributes or {}).items():
            v = np.asarray(values, dtype=np.float32)
            mesh.add_attribute(aname, v.shape[1], Fl(v.ravel()))
        params.update()
    return mesh


def load(mi, d):
    """``mi.load_dict(d)`` as a native section (a signal waits for it: radiosity.runtime.interrupts)."""
    with native():
        return mi.load_dict(d)


def diffuse_dict(rgb):
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [float(x) for x in rgb]}}


def diffuse(mi, rgb):
    return load(mi, diffuse_dict(rgb))


def two_sided(scene):
    """The two-sided surfaces that path tracing renders as one mesh with Mitsuba's ``twosided``
    BSDF: ``{front: back}`` of the pairs of :meth:`radiosity.scene.model.Scene.twins` of which at most one
    emits, the emitting one as the front (Mitsuba's area emitter shines from the front alone, as the
    solver's does). Two coincident one-sided meshes would z-fight. A pair that emits on both sides
    stays two meshes."""
    out = {}
    for i, j in scene.twins():
        ei, ej = (scene.material_of(scene.surfaces[k]).emissive for k in (i, j))
        if ei and ej:
            continue
        if ej:
            i, j = j, i
        out[i] = j
    return out


def path_scene(mi, scene, spp, *, max_depth=-1, resolution=None, sampler="independent"):
    """The scene for unbiased path tracing (diffuse BSDFs, area emitters, all bounces); ``sampler``
    the pixel sampler (a render with its own seed is an independent scramble of any of them)."""
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": int(max_depth)},
         "sensor": sensor_dict(mi, scene.camera, spp, resolution, points=_vertices(scene), sampler=sampler)}
    back = two_sided(scene)
    for i, (s, (name, v, f)) in enumerate(zip(scene.surfaces, surface_triangles(scene))):
        if i in back.values():
            continue  # the back of a two-sided surface: its front's mesh carries it
        m = scene.material_of(s)
        em = None
        if m.emissive:
            em = load(mi, {"type": "area", "radiance": {"type": "rgb", "value": m.radiance.tolist()}})
        bsdf = diffuse(mi, m.reflectance)
        if i in back:  # one mesh with Mitsuba's two-sided BSDF: two coincident meshes would z-fight
            bsdf = load(mi, {"type": "twosided", "front": diffuse_dict(m.reflectance),
                             "back": diffuse_dict(scene.material_of(scene.surfaces[back[i]]).reflectance)})
        d[shape_id(i, name)] = triangle_mesh(mi, name, v, f, bsdf=bsdf, emitter=em)
    with native():
        return mi.load_dict(d)


def geometry_scene(mi, scene):
    """Shapes only, for shadow rays (``scene.ray_test``)."""
    d = {"type": "scene"}
    black = diffuse(mi, [0.0, 0.0, 0.0])
    for i, (name, v, f) in enumerate(surface_triangles(scene)):
        d[shape_id(i, name)] = triangle_mesh(mi, name, v, f, bsdf=black)
    with native():
        return mi.load_dict(d)


def emissive_scene(mi, camera, vertices, faces, *, vertex_radiance=None, face_radiance=None, spp=16,
                   resolution=None, sampler="independent"):
    """A mesh that shows given radiances through the camera (``path``, ``max_depth`` 1).

    Exactly one of ``vertex_radiance`` (``(n, 3)``, Gouraud-interpolated) and
    ``face_radiance`` (``(m, 3)``, constant per face) is given. ``sampler``: the pixel sampler (a shown
    solution takes :data:`DISPLAY_SAMPLER`).
    """
    if (vertex_radiance is None) == (face_radiance is None):
        raise ValueError("give exactly one of vertex_radiance and face_radiance")
    name, values = ("vertex_color", vertex_radiance) if vertex_radiance is not None else ("face_color", face_radiance)
    em = load(mi, {"type": "area", "radiance": {"type": "mesh_attribute", "name": name}})
    mesh = triangle_mesh(mi, "solution", vertices, faces, bsdf=diffuse(mi, [0.0, 0.0, 0.0]), emitter=em,
                         attributes={name: values})
    return load(mi, {"type": "scene", "integrator": {"type": "path", "max_depth": 1},
                     "sensor": sensor_dict(mi, camera, spp, resolution, points=vertices, sampler=sampler),
                     "solution": mesh})


def aov_integrator(mi):
    """An integrator that writes only the albedo and shading normal at the first hit (for a
    denoiser's auxiliary images): :func:`render` with it returns ``(h, w, 6)``, albedo then
    normal. About 6 % of a path-traced render's time at the same spp (the Vega room); rendering
    them inside the path tracer's pass (``aov`` around ``path``) instead costs twice the plain
    render."""
    return load(mi, {"type": "aov", "aovs": "albedo:albedo,nn:sh_normal"})


def render(mi, mscene, *, seed=0, spp=None, integrator=None, sensor=None):
    """Render synchronously, ``-> (h, w, 3) float32`` (with an :func:`aov_integrator`, ``(h, w, 6)``);
    ``sensor``: another sensor than the scene's (its film's size or crop window sets the shape)."""
    import drjit as dr

    from radiosity.runtime.resources import check_render

    kw = {} if integrator is None else {"integrator": integrator}
    if sensor is not None:
        kw["sensor"] = sensor
    film = (sensor if sensor is not None else mscene.sensors()[0]).film()
    w, h = (int(x) for x in film.crop_size())
    check_render(w, h, spp or (sensor if sensor is not None else mscene.sensors()[0]).sampler().sample_count(),
                 "the render")
    with native():  # a signal waits for the pass (radiosity.runtime.interrupts)
        img = mi.render(mscene, seed=int(seed), spp=int(spp) if spp else 0, **kw)
        out = np.array(img, dtype=np.float32)
        dr.sync_thread()
    return out if integrator is not None else out[..., :3]


def shape_id(index, name):
    """The Mitsuba id of surface ``index``: unique by construction (the index comes first), readable
    (the name follows, every character but ASCII letters and digits as ``_``)."""
    return f"s{index:05d}_" + "".join(c if c.isascii() and c.isalnum() else "_" for c in name)


def xml_id(kind, index, name):
    """The id of an exported shape (``kind`` ``"s"``), BSDF (``"m"``) or two-sided BSDF naming a back
    surface (``"b"``): unique by its index, the
    exact name after a space (Mitsuba takes any string as an id; XML attributes escape it)."""
    return f"{kind}{index:05d} {name}"


def _comment(text):
    """``text`` safe inside an XML comment: no ``--``, no markup, no control characters."""
    text = "".join(c if c.isprintable() else "?" for c in str(text))
    while "--" in text:
        text = text.replace("--", "- -")
    return text + " " if text.endswith("-") else text


def export_xml(scene, path, *, spp=256):
    """Write the scene as a Mitsuba 3 XML file plus one PLY per surface.

    The meshes go to ``<stem>_meshes/`` beside the XML. ``mitsuba PATH``
    renders the same image as :func:`path_scene` with the same seed and spp.
    """
    path = Path(path)
    mesh_dir = path.parent / f"{path.stem}_meshes"
    c = scene.camera
    near, far = clip_planes(c, _vertices(scene))

    def vec(a):
        return ", ".join(repr(float(x)) for x in a)

    lines = ['<?xml version="1.0" encoding="utf-8"?>',
             f"<!-- {_comment(scene.name)} (scene hash {scene.digest}), exported by radiosity -->",
             '<scene version="3.0.0">',
             '    <integrator type="path"><integer name="max_depth" value="-1"/></integrator>',
             '    <sensor type="perspective">',
             f'        <float name="fov" value="{float(c.fov)!r}"/>',
             '        <string name="fov_axis" value="x"/>',
             f'        <float name="near_clip" value="{near!r}"/>',
             f'        <float name="far_clip" value="{far!r}"/>',
             '        <transform name="to_world">',
             f'            <lookat origin="{vec(c.origin)}" target="{vec(c.target)}" up="{vec(c.up)}"/>',
             '        </transform>',
             f'        <sampler type="independent"><integer name="sample_count" value="{int(spp)}"/></sampler>',
             '        <film type="hdrfilm">',
             f'            <integer name="width" value="{c.resolution[0]}"/>',
             f'            <integer name="height" value="{c.resolution[1]}"/>',
             '            <string name="pixel_format" value="rgb"/>',
             f'            <rfilter type="{FILTER}"/>',
             '        </film>',
             '    </sensor>']
    # ids carry the exact names after an index that keeps them unique (radiosity.scene.importer reads
    # them back); a material is one diffuse BSDF, its radiance an area emitter on each shape; a
    # two-sided surface is one shape whose two-sided BSDF's id names its back
    mat_ids = {}
    for k, (mname, m) in enumerate(scene.materials.items()):
        mat_ids[mname] = xml_id("m", k, mname)
        lines.append(f'    <bsdf type="diffuse" id={quoteattr(mat_ids[mname])}><rgb name="reflectance" '
                     f'value="{vec(m.reflectance)}"/></bsdf>')
    back = two_sided(scene)  # one mesh with a two-sided BSDF (whose id names the back surface)
    for i, s in enumerate(scene.surfaces):
        if i in back.values():
            continue
        m = scene.material_of(s)
        fname = f"{shape_id(i, s.name)}.ply"
        v, f = s.loop_triangles()
        write_ply(mesh_dir / fname, v, f, double=True)
        rel = os.path.relpath(mesh_dir / fname, path.parent)
        lines += [f'    <shape type="ply" id={quoteattr(xml_id("s", i, s.name))}>',
                  f'        <string name="filename" value={quoteattr(rel)}/>',
                  '        <boolean name="face_normals" value="true"/>']
        if i in back:
            b = scene.surfaces[back[i]]
            refs = [mat_ids[s.material]] + ([mat_ids[b.material]] if b.material != s.material else [])
            lines.append(f'        <bsdf type="twosided" id={quoteattr(xml_id("b", back[i], b.name))}>'
                         + "".join(f"<ref id={quoteattr(r)}/>" for r in refs) + "</bsdf>")
        else:
            lines.append(f'        <ref id={quoteattr(mat_ids[s.material])}/>')
        if m.emissive:
            lines.append(f'        <emitter type="area"><rgb name="radiance" value="{vec(m.radiance)}"/></emitter>')
        lines.append("    </shape>")
    lines.append("</scene>")
    with atomic_path(path) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    return path
