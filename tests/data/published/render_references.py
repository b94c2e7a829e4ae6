"""Plain-Mitsuba references of the published scenes in this folder, rendered from the original files.

Each reference is ``<scene>/reference.exr`` (linear RGB float32 mean and its ``variance.RGB`` layer,
the variance of that mean per pixel, from the spread of independent passes) and
``<scene>/reference.json`` (how it was rendered, the source file's SHA-256, the standard errors).

What is Mitsuba's own and what is set here:

* an XML file is loaded by ``mi.load_file`` from a copy in a temporary folder (beside copies of its
  meshes) in which only the render settings are replaced: the integrator by ``path`` with
  ``max_depth`` -1 (every bounce; Russian roulette from depth 5, Mitsuba's default), the sensor's
  sampler by ``multijitter``, the film's size by :data:`RESOLUTION` and its reconstruction filter by
  ``box`` (the filter of this project's renders, so that pixels compare one to one); the geometry,
  the BSDFs, the emitters and the camera are the file's;
* an OBJ file has no camera, BSDFs or emitters: each ``usemtl`` group of its faces is written, its
  ``v`` and ``f`` lines as they stand, to an OBJ of its own that Mitsuba's OBJ loader reads (it
  splits an n-gon into a fan of triangles, as it does in the original file) with a one-sided
  ``diffuse`` BSDF of the MTL's ``Kd`` and, where ``Ke`` is not zero, an ``area`` emitter of it; the
  camera is :data:`OBJ_CAMERA`. The reader here is independent of ``radiosity.scene.importer``.

Pass ``k`` renders with seed ``SEED * PASSES + k``. Run from the repository root::

    python tests/data/published/render_references.py [SCENE ...]

35 to 50 s a scene on two busy cores, under 3 minutes for the three (``render_time_s`` in each sidecar).
"""

from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESOLUTION = (128, 128)
SPP_PER_PASS = 256  # a 16 x 16 multijitter grid
PASSES = 16
SEED = 0
SAMPLER = "multijitter"
#: the camera of the OBJ's reference (and of its import in the tests, which replace the one
#: ``radiosity import`` places): Bitterli's Cornell box camera (scene_v3.xml), which frames the open
#: side of McGuire's box (of the same size) the same way; the importer's own choice for
#: CornellBox-Original.obj (origin (-0.01, 0.995, 0.8885), 40 degrees) sees only the back wall and a
#: side of the tall box, no light and no shadow
OBJ_CAMERA = {"origin": [0.0, 1.0, 6.8], "target": [0.0, 1.0, 5.8], "up": [0.0, 1.0, 0.0], "fov": 19.5,
              "fov_axis": "x"}
#: the scenes with a reference: folder -> scene file
SCENES = {
    "mitsuba-cbox": "cbox.xml",
    "bitterli-cornell-box": "scene_v3.xml",
    "mcguire-cornell-box": "CornellBox-Original.obj",
}


def sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _set(parent, tag, name, value):
    """Set ``<tag name=name value=...>`` under ``parent`` (added when missing)."""
    for c in parent:
        if c.tag == tag and c.get("name") == name:
            c.set("value", str(value))
            return
    ET.SubElement(parent, tag, name=name, value=str(value))


def xml_copy(src, tmp):
    """A copy of the XML scene folder ``src.parent`` in ``tmp`` with only the render settings replaced;
    returns the copy's path and the list of edits."""
    dst = Path(tmp) / "scene"
    shutil.copytree(src.parent, dst)
    tree = ET.parse(src)
    root = tree.getroot()
    edits = []
    for old in [c for c in root if c.tag == "integrator"]:
        root.remove(old)
        edits.append(f"integrator {old.get('type')!r} replaced")
    integ = ET.Element("integrator", type="path")
    ET.SubElement(integ, "integer", name="max_depth", value="-1")
    root.insert(0, integ)
    edits.append("integrator: path, max_depth -1")
    sensors = [c for c in root if c.tag == "sensor"]
    if len(sensors) != 1:
        raise SystemExit(f"{src}: expected one sensor, found {len(sensors)}")
    sensor = sensors[0]
    for old in [c for c in sensor if c.tag == "sampler"]:
        sensor.remove(old)
        edits.append(f"sampler {old.get('type')!r} replaced")
    sampler = ET.SubElement(sensor, "sampler", type=SAMPLER)
    ET.SubElement(sampler, "integer", name="sample_count", value=str(SPP_PER_PASS))
    film = [c for c in sensor if c.tag == "film"][0]
    _set(film, "integer", "width", RESOLUTION[0])
    _set(film, "integer", "height", RESOLUTION[1])
    for old in [c for c in film if c.tag == "rfilter"]:
        film.remove(old)
        edits.append(f"rfilter {old.get('type')!r} replaced")
    ET.SubElement(film, "rfilter", type="box")
    edits.append(f"film {RESOLUTION[0]} x {RESOLUTION[1]}, box filter; sampler {SAMPLER}, {SPP_PER_PASS} spp a pass")
    out = dst / src.name
    tree.write(out)
    return out, edits


def read_mtl(path):
    """``{name: {"Kd": [r, g, b], "Ke": [r, g, b]}}`` of an MTL file."""
    mats, cur = {}, None
    for line in path.read_text().splitlines():
        w = line.split("#", 1)[0].split()
        if not w:
            continue
        if w[0] == "newmtl":
            cur = mats.setdefault(" ".join(w[1:]), {"Kd": [0.0, 0.0, 0.0], "Ke": [0.0, 0.0, 0.0]})
        elif w[0] in ("Kd", "Ke") and cur is not None:
            cur[w[0]] = [float(x) for x in w[1:4]]
    return mats


def obj_shapes(src, tmp):
    """The Mitsuba shapes of an OBJ and its MTL: one OBJ file per ``usemtl`` group in ``tmp``."""
    verts, groups, mtl, cur = [], {}, None, None
    for line in src.read_text().splitlines():
        w = line.split("#", 1)[0].split()
        if not w:
            continue
        if w[0] == "v":
            verts.append(" ".join(w[1:4]))
        elif w[0] == "mtllib":
            mtl = src.parent / " ".join(w[1:])
        elif w[0] == "usemtl":
            cur = " ".join(w[1:])
        elif w[0] == "f":
            idx = [int(x.split("/")[0]) for x in w[1:]]
            groups.setdefault(cur, []).append([i - 1 if i > 0 else len(verts) + i for i in idx])
    mats = read_mtl(mtl)
    shapes = {}
    for k, (name, faces) in enumerate(groups.items()):
        used = sorted({i for f in faces for i in f})
        new = {i: j + 1 for j, i in enumerate(used)}
        p = Path(tmp) / f"group{k:02d}.obj"
        p.write_text("".join(f"v {verts[i]}\n" for i in used)
                     + "".join("f " + " ".join(str(new[i]) for i in f) + "\n" for f in faces))
        m = mats[name]
        shape = {"type": "obj", "filename": str(p), "face_normals": True,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": m["Kd"]}}}
        if any(m["Ke"]):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": m["Ke"]}}
        shapes[f"{k:02d}_{name}"] = shape
    return shapes


def obj_scene(mi, src, tmp):
    c = OBJ_CAMERA
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": -1},
         "sensor": {"type": "perspective", "fov": c["fov"], "fov_axis": c["fov_axis"],
                    "to_world": mi.ScalarTransform4f().look_at(origin=c["origin"], target=c["target"], up=c["up"]),
                    "sampler": {"type": SAMPLER, "sample_count": SPP_PER_PASS},
                    "film": {"type": "hdrfilm", "width": RESOLUTION[0], "height": RESOLUTION[1],
                             "rfilter": {"type": "box"}, "pixel_format": "rgb"}}}
    d.update(obj_shapes(src, tmp))
    edits = ["each usemtl group's faces in an OBJ of its own; diffuse Kd, area emitter Ke",
             f"camera {c}", f"film {RESOLUTION[0]} x {RESOLUTION[1]}, box filter; sampler {SAMPLER}, "
             f"{SPP_PER_PASS} spp a pass", "integrator: path, max_depth -1"]
    return mi.load_dict(d), edits


def standard_errors(mean, var):
    lum = np.array([0.2126, 0.7152, 0.0722])
    m, v = mean @ lum, var @ lum ** 2
    return {"image_mean": float(np.sqrt(v.sum()) / m.size / m.mean()),
            "pixel_median": float(np.median(np.sqrt(v[m > 0]) / m[m > 0]))}


def render_one(name, mi):
    src = HERE / name / SCENES[name]
    with tempfile.TemporaryDirectory() as tmp:
        if src.suffix == ".xml":
            path, edits = xml_copy(src, tmp)
            scene = mi.load_file(str(path))
        else:
            scene, edits = obj_scene(mi, src, tmp)
        s1 = s2 = None
        t0 = time.perf_counter()
        for k in range(PASSES):
            img = np.array(mi.render(scene, seed=SEED * PASSES + k), dtype=np.float64)[..., :3]
            s1 = img if s1 is None else s1 + img
            s2 = img * img if s2 is None else s2 + img * img
            print(f"{name}: pass {k + 1}/{PASSES}", file=sys.stderr)
        seconds = time.perf_counter() - t0
    mean = s1 / PASSES
    var = np.maximum(s2 / PASSES - mean * mean, 0.0) / (PASSES - 1)
    return mean.astype(np.float32), var.astype(np.float32), seconds, edits


def main(names):
    import drjit as dr
    import mitsuba as mi

    from radiosity.io.files import write_exr, write_json
    from radiosity.runtime import backend

    backend.mitsuba(None)  # the variant and libLLVM this project uses (llvm_ad_rgb)
    for name in names or SCENES:
        mean, var, seconds, edits = render_one(name, mi)
        src = HERE / name / SCENES[name]
        out = HERE / name / "reference.exr"
        meta = {"source": SCENES[name], "source_sha256": sha256(src), "renderer": "plain Mitsuba",
                "variant": mi.variant(), "mitsuba": mi.__version__, "drjit": dr.__version__,
                "resolution": list(RESOLUTION), "spp": SPP_PER_PASS * PASSES, "passes": PASSES,
                "spp_per_pass": SPP_PER_PASS, "sampler": SAMPLER, "seed": SEED, "pixel_filter": "box",
                "integrator": "path (max_depth -1, Russian roulette from depth 5)", "changes": edits,
                "render_time_s": round(seconds, 2), "image_mean": [float(x) for x in mean.mean(axis=(0, 1))],
                "rel_stderr": standard_errors(mean, var),
                "regenerate": f"python tests/data/published/render_references.py {name}"}
        if src.suffix == ".obj":
            meta["camera"] = OBJ_CAMERA
        write_exr(out, mean, variance=var, header={"source_sha256": meta["source_sha256"], "spp": meta["spp"]})
        write_json(out.with_suffix(".json"), meta)
        print(f"wrote {out}: {meta['spp']} spp in {seconds:.1f} s, relative standard error of the mean "
              f"{meta['rel_stderr']['image_mean']:.2e}")


if __name__ == "__main__":
    main(sys.argv[1:])
