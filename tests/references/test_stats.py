"""The per-pixel statistical test of renders against a reference (radiosity.references.stats)."""

import tomllib

from helpers import fresh_render
from radiosity.references.render import load_reference
from radiosity.references.stats import welch_test
from radiosity.scene.format import load_scene, parse_scene


def test_statistical_test_detects_a_2_percent_change(tmp_path):
    """The same test rejects a render of the scene with the white reflectance lowered by 2 %."""
    scene = load_scene("cornell-box")
    ref = load_reference(scene)
    doc = tomllib.loads(scene.path.read_text())
    doc["materials"]["white"]["reflectance"] = [0.98 * x for x in doc["materials"]["white"]["reflectance"]]
    darker = parse_scene(doc, tmp_path / "darker.toml")
    mean, var, dof = fresh_render(darker)
    assert not welch_test(ref.image, ref.variance, ref.meta["passes"] - 1, mean, var, dof, block=16).passed
