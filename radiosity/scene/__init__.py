"""Scenes of planar polygons: the model, its TOML format, the files it reads and the importers.

=========================  ================================================================
module                     holds
=========================  ================================================================
:mod:`.model`              :class:`Scene`, :class:`Surface`, :class:`Material`, :class:`Camera`
:mod:`.format`             the TOML format: :func:`load_scene`, :func:`parse_scene`, built-ins
:mod:`.files`              size-limited reads, mesh files, :class:`SceneError`
:mod:`.lighting`           the check that something in a scene can be lit
:mod:`.importer`           Mitsuba XML and OBJ files as scene data
:mod:`.mitsuba_xml`        Mitsuba 3 XML through Mitsuba's own parser
:mod:`.obj`                OBJ and MTL files
:mod:`.facets`             triangle meshes back to planar polygons
:mod:`.mitsuba_scene`      a scene as Mitsuba objects: camera, film, shapes, export
=========================  ================================================================
"""


from radiosity.runtime.lazy import lazy_exports

#: the package's public names, each imported from its module on first use
__getattr__, __all__ = lazy_exports(__name__, {
    "Camera": "radiosity.scene.model",
    "Material": "radiosity.scene.model",
    "Scene": "radiosity.scene.model",
    "SceneError": "radiosity.scene.files",
    "Surface": "radiosity.scene.model",
    "builtin_scenes": "radiosity.scene.format",
    "load_scene": "radiosity.scene.format",
    "parse_scene": "radiosity.scene.format",
    "scene_hash": "radiosity.scene.model",
})
