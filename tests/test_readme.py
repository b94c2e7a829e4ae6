"""The README's examples run as written: the Python example and the worked example of a mesher."""

import re
import types
from pathlib import Path

import numpy as np
import pytest

from radiosity.meshers import MESHERS, build_mesh
from radiosity.options import OptionError

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)


def test_the_python_example_runs(capsys):
    exec(compile(BLOCKS[0], "README.md (Python example)", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    coarse, fine = (int(line.split()[1]) for line in lines)
    assert fine > coarse > 0  # a lower bf_eps refines more


def test_the_worked_mesher_registers_meshes_and_is_checked(scene):
    """The README's ``grid`` mesher: registered by its module, each convex piece of a square
    surface cut into n x n cells whose areas tile the surface, its option checked by the schema."""
    module = types.ModuleType("radiosity.meshers.grid")
    module.__package__ = "radiosity.meshers"
    try:
        exec(compile(BLOCKS[1], "README.md (mesher example)", "exec"), module.__dict__)
        s = scene("cornell-box")
        m = build_mesh(s, "grid", n=3)
        h = m.hierarchy
        floor = s.surface_index("floor")
        leaves = h.leaves[h.surface[h.leaves] == floor]
        assert len(leaves) == 9 and m.stats.details == {"cells_per_side": 3}
        assert h.area[leaves].sum() == pytest.approx(s.surfaces[floor].area, rel=1e-9)
        assert np.allclose(h.area[leaves], s.surfaces[floor].area / 9, rtol=0.05)
        for bad in (0, 65, 2.5):
            with pytest.raises(OptionError, match="option 'n' must be an integer in"):
                build_mesh(s, "grid", n=bad)
    finally:
        MESHERS.pop("grid", None)
