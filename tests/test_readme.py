"""The documentation's examples run as written: the README's Python example and display, and the
worked example of a mesher in docs/meshers.md."""

import re
import types
from pathlib import Path

import numpy as np
import pytest

from radiosity.meshers import MESHERS, build_mesh
from radiosity.options import OptionError

ROOT = Path(__file__).resolve().parent.parent
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
MESHER_BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "meshers.md").read_text(), flags=re.S)


def test_the_python_example_runs(capsys):
    exec(compile(BLOCKS[0], "README.md (Python example)", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    coarse, fine = (int(line.split()[1]) for line in lines)
    assert fine > coarse > 0  # a lower bf_eps refines more


def test_the_worked_mesher_registers_meshes_and_is_checked(scene):
    """The ``grid`` mesher of docs/meshers.md: registered by its module, each convex piece of a square
    surface cut into n x n cells whose areas tile the surface, its option checked by the schema."""
    module = types.ModuleType("radiosity.meshers.grid")
    module.__package__ = "radiosity.meshers"
    try:
        exec(compile(MESHER_BLOCKS[0], "docs/meshers.md (mesher example)", "exec"), module.__dict__)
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


def test_the_display_example_registers_a_display(scene, mesh):
    """The README's ``halved`` display: registered by its decorator and built by ``reconstruct``."""
    from radiosity.display.reconstruct import DISPLAY_REGISTRY, reconstruct
    from radiosity.solver.hierarchical import solve
    from radiosity.solver.options import SolveOptions

    s = scene("triangle-occluder")
    solution = solve(s, mesh(s, "uniform"), SolveOptions(bf_eps=1e-3), progress=False)
    try:
        exec(compile(BLOCKS[1], "README.md (display example)", "exec"), {})
        a, b = reconstruct(solution, "constant"), reconstruct(solution, "halved")
        assert b.display == "halved" and np.array_equal(b.values, 0.5 * a.values)
    finally:
        DISPLAY_REGISTRY.pop("halved", None)
