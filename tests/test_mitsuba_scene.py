"""The scene as Mitsuba objects: the exported XML renders the same image."""



from radiosity import backend
from radiosity.mitsuba_scene import export_xml
from radiosity.references.render import render_passes
from radiosity.references.stats import welch_test
from radiosity.scene import load_scene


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
