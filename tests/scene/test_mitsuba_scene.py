"""The scene as Mitsuba objects: the exported XML renders the same image."""



from radiosity.references.render import render_passes
from radiosity.references.stats import welch_test
from radiosity.runtime import backend
from radiosity.scene.format import load_scene
from radiosity.scene.mitsuba_scene import export_xml


def test_exported_xml_renders_the_same_image(tmp_path):
    """`radiosity export --mitsuba-xml` gives a file that plain Mitsuba renders to the same image.

    (Not bit-identical: the PLY files and in-memory meshes order shapes differently, so the
    sampler's random numbers go elsewhere; the two renders must agree statistically.)
    """
    scene = load_scene("vega-room")
    xml = export_xml(scene, tmp_path / "vega.xml", spp=16)
    mi = backend.mitsuba()
    from_xml = mi.load_file(str(xml))
    a, va, _, _ = render_passes(scene, spp=64, passes=8, seed=11, progress=False, mscene=from_xml)
    b, vb, _, _ = render_passes(scene, spp=64, passes=8, seed=12, progress=False, sampler="independent")
    res = welch_test(b, vb, 7, a, va, 7, block=8)
    assert res.passed, f"min p {res.min_p:.3g} < {res.threshold:.3g} at block {res.worst_block}"
    assert abs(a.mean() / b.mean() - 1) < 0.01


TWO_SIDED = """<?xml version="1.0"?>
<scene version="3.0.0">
  <integrator type="path"/>
  <bsdf type="twosided" id="white"><bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.7, 0.7"/></bsdf></bsdf>
  <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.7, 0.15, 0.1"/></bsdf>
  <bsdf type="diffuse" id="blue"><rgb name="reflectance" value="0.1, 0.2, 0.7"/></bsdf>
  <bsdf type="diffuse" id="lamp"><rgb name="reflectance" value="0.5, 0.5, 0.5"/></bsdf>
  <sensor type="perspective">
    <float name="fov" value="60"/>
    <transform name="to_world"><lookat origin="0, 1, 3.2" target="0, 1, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="48"/></film>
  </sensor>
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale value="1.5"/><rotate x="1" angle="-90"/></transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="to_world"><scale value="1.5"/><rotate x="1" angle="90"/><translate y="2"/></transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="back">
    <transform name="to_world"><scale value="1.5"/><translate y="1" z="-1.5"/></transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="left">
    <transform name="to_world"><scale value="1.5"/><rotate y="1" angle="90"/><translate x="-1.5" y="1"/></transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="right">
    <transform name="to_world"><scale value="1.5"/><rotate y="1" angle="-90"/><translate x="1.5" y="1"/></transform>
    <ref id="white"/>
  </shape>
  <shape type="rectangle" id="card">
    <transform name="to_world">
      <scale x="0.45" y="0.6"/><rotate y="1" angle="35"/><translate x="0.2" y="0.8" z="-0.2"/>
    </transform>
    <bsdf type="twosided"><ref id="red"/><ref id="blue"/></bsdf>
  </shape>
  <shape type="rectangle" id="light">
    <transform name="to_world"><scale value="0.35"/><rotate x="1" angle="90"/><translate y="1.98"/></transform>
    <ref id="lamp"/><emitter type="area"><rgb name="radiance" value="6, 6, 6"/></emitter>
  </shape>
</scene>
"""


def test_a_two_sided_scene_renders_as_plain_mitsuba_renders_the_original(tmp_path, monkeypatch):
    """A scene of two-sided surfaces (each imported as a polygon and its back-facing twin), path
    traced by the project (`radiosity reference`'s renderer) and by plain Mitsuba from the exported
    XML, agrees with plain Mitsuba of the original file: the pairs render as one mesh with
    Mitsuba's two-sided BSDF, front and back colours kept. Rendered as two coincident one-sided
    meshes instead, the pairs z-fight and the image is far darker: the test would see it."""
    from radiosity.scene import mitsuba_scene
    from radiosity.scene.format import parse_scene
    from radiosity.scene.importer import import_scene

    src = tmp_path / "two-sided.xml"
    src.write_text(TWO_SIDED)
    data, _ = import_scene(src)
    scene = parse_scene(data, src)
    assert len(scene.twins()) == 6
    back = {scene.surfaces[j].name: scene.material_of(scene.surfaces[j]).reflectance.tolist()
            for _, j in scene.twins()}
    assert back["card.back"] == [0.1, 0.2, 0.7]
    mi = backend.mitsuba()
    kw = dict(spp=256, passes=8, progress=False)
    truth, vt, _, _ = render_passes(scene, seed=1, mscene=mi.load_file(str(src)), **kw)
    ours, vo, _, _ = render_passes(scene, seed=2, sampler="independent", **kw)
    xml = export_xml(scene, tmp_path / "exported.xml", spp=16)
    exported, ve, _, _ = render_passes(scene, seed=3, mscene=mi.load_file(str(xml)), **kw)
    for img, var in ((ours, vo), (exported, ve)):
        assert abs(img.mean() / truth.mean() - 1) < 0.01
        res = welch_test(truth, vt, 7, img, var, 7, block=8)
        assert res.passed, f"min p {res.min_p:.3g} < {res.threshold:.3g} at block {res.worst_block}"
    # the round trip keeps the back's name and material
    again, _ = import_scene(xml)
    assert parse_scene(again, xml).digest == scene.digest
    monkeypatch.setattr(mitsuba_scene, "two_sided", lambda s: {})
    fought, _, _, _ = render_passes(scene, seed=2, sampler="independent", **kw)
    assert fought.mean() / truth.mean() < 0.9
