"""Scenes from other formats: Mitsuba 3 XML and OBJ (with its MTL), as this project's scene data.

:func:`import_scene` turns a file into the dictionary that :func:`radiosity.scene.format.parse_scene`
validates (the TOML document's structure: ``camera``, ``materials``, ``[[polygon]]``), plus notes
naming everything the file holds that the solver does not use. Anything that would change the
scene and cannot be represented is an error naming the file, the element and the problem; nothing
is dropped without a note.

Mitsuba XML is read with Mitsuba's own parser (:mod:`radiosity.scene.mitsuba_xml`): ``rectangle``, ``cube``,
``obj`` and ``ply`` shapes with ``to_world`` transforms; ``diffuse`` BSDFs (``twosided``, with one
BSDF or a front and a back, gives each polygon a back-facing twin); ``area`` emitters; the
``perspective`` sensor and its film. Files written by :func:`radiosity.scene.mitsuba_scene.export_xml`
come back with the same scene hash (their ids carry the names, their PLY files the contours).

OBJ: faces are polygons (n-gons kept whole); ``usemtl`` picks the MTL material, whose ``Kd`` is
the reflectance and ``Ke`` the radiance (:mod:`radiosity.scene.obj`). An OBJ has no camera:
:func:`radiosity.scene.obj.default_camera` places one where it sees the most front-facing surface
(edit ``[camera]`` in the written TOML).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from radiosity.scene.facets import clean_faces, clean_note, clean_triangles, mesh_loops, triangle_polygons  # noqa: F401
from radiosity.scene.files import SceneError
from radiosity.scene.obj import obj_scene


class ImportNote(UserWarning):
    """Something an imported file holds that the scene does not keep (a note, not an error)."""


#: file suffixes read as scenes besides TOML
FORMATS = (".xml", ".obj")


def import_scene(path, *, allow_outside=False, approximate_materials=False):
    """The scene data of a Mitsuba XML or OBJ file.

    ``allow_outside``: files it refers to (meshes, material libraries) may lie outside its folder.
    ``approximate_materials``: materials that are not diffuse (an OBJ's specular or textured MTL
    materials, an XML file's conductors, plastics, textured diffuse BSDFs...) are approximated as
    diffuse, each with a note (:func:`radiosity.scene.obj.read_mtl`,
    :func:`radiosity.scene.mitsuba_xml.approximate_albedo`), instead of refused.

    Returns
    -------
    data : dict
        For :func:`radiosity.scene.format.parse_scene`.
    notes : list of str
        What the file holds that the scene does not keep, and why.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".xml":
        from radiosity.scene.mitsuba_xml import xml_scene  # imports Mitsuba (about a second): the XML path only

        return xml_scene(path, allow_outside, approximate_materials)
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
