"""The distribution: one-way imports, modules of one concept, and a wheel that works from anywhere."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: the import name of each folder of the repository that is installed
PACKAGES = {"radiosity": "radiosity", "references": "radiosity.references", "comparisons": "radiosity.comparisons",
            "scenes": "radiosity.scenes"}
MAX_LINES = 800


def _modules():
    """Module name -> path of every module of the installed folders."""
    out = {}
    for folder, name in PACKAGES.items():
        for p in sorted((ROOT / folder).rglob("*.py")):
            rel = p.relative_to(ROOT / folder).with_suffix("")
            parts = [x for x in rel.parts if x != "__init__"]
            out[".".join([name, *parts])] = p
    return out


def _imports(name, path, modules):
    """Modules of ``modules`` that module ``name`` imports (at any depth of its code)."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    deps = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                deps.add(full if full in modules else base)
        elif isinstance(node, ast.Import):
            deps.update(a.name for a in node.names)
    return {d for d in deps if d in modules and d != name}


def test_no_import_cycle_and_no_module_over_800_lines():
    """Data flows one way (scene -> mesh -> solve -> reconstruct -> render -> compare): the import
    graph of the installed modules has no cycle, and no module exceeds 800 lines."""
    modules = _modules()
    graph = {m: _imports(m, p, modules) for m, p in modules.items()}
    state, cycles = {}, []

    def visit(u, stack):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                cycles.append(" -> ".join(stack[stack.index(v):] + [v]))
            elif v not in state:
                visit(v, stack)
        stack.pop()
        state[u] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycles, cycles
    long = {m: len(p.read_text().splitlines()) for m, p in modules.items()}
    assert max(long.values()) <= MAX_LINES, {m: n for m, n in long.items() if n > MAX_LINES}
    # the stages import in the order of the data flow, never back: a module imports its own stage
    # and the stages before it (the edges, options, io and runtime, from anywhere)
    back = sorted(f"{m} -> {d}" for m in graph for d in graph[m] if _stage(d) > _stage(m))
    assert not back, back


#: the subpackages in the order the data flows; a module of one may import only those before it
STAGES = ["radiosity.runtime", "radiosity.io", "radiosity.options", "radiosity.geometry", "radiosity.scene",
          "radiosity.elements", "radiosity.visibility", "radiosity.meshers", "radiosity.solver", "radiosity.display",
          "radiosity.pipeline", "radiosity.references", "radiosity.scenes", "radiosity.comparisons", "radiosity.cli",
          "radiosity.__main__"]


def _stage(module):
    """The rank of a module's stage in :data:`STAGES` (the package's own ``__init__`` first)."""
    if module == "radiosity":
        return -1
    return next((k for k, s in enumerate(STAGES) if module == s or module.startswith(s + ".")), None)


def test_the_stages_are_subpackages_in_the_order_of_the_data_flow():
    """Every module lies in one stage of :data:`STAGES`, and each stage's folder holds a package."""
    modules = _modules()
    outside = sorted(m for m in modules if _stage(m) is None)
    assert not outside, outside
    for s in STAGES:
        assert s in modules, s
    flat = sorted(p.name for p in (ROOT / "radiosity").glob("*.py"))
    assert flat == ["__init__.py", "__main__.py", "cli.py", "options.py", "pipeline.py"], flat


def _run(args, cwd, env):
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_the_wheel_works_from_any_directory(tmp_path):
    """A wheel built from the checkout and installed into an empty folder (on PYTHONPATH, the
    dependencies from this environment) runs ``scenes``, ``preview`` and ``solve`` from an empty
    folder: the built-in scenes, variants, thresholds and committed references are package data."""
    wheels, target, work = tmp_path / "wheels", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    env = dict(os.environ, PIP_DISABLE_PIP_VERSION_CHECK="1")
    r = _run(["-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(ROOT)], tmp_path, env)
    assert r.returncode == 0, r.stderr[-3000:]
    (wheel,) = wheels.glob("radiosity-*.whl")
    r = _run(["-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)], tmp_path, env)
    assert r.returncode == 0, r.stderr[-3000:]
    env = dict(env, PYTHONPATH=str(target), RADIOSITY_PROGRESS="0")
    r = _run(["-c", "import radiosity, radiosity.references.render as rr, radiosity.comparisons.variants as cv; "
                    "print(radiosity.__file__); print(rr.STORE); print(cv.DEFAULT_FILE)"], work, env)
    assert r.returncode == 0, r.stderr
    assert all(line.startswith(str(target)) for line in r.stdout.split()), r.stdout
    r = _run(["-m", "radiosity", "scenes"], work, env)
    assert r.returncode == 0, r.stderr
    for name in ("cornell-box", "triangle-occluder", "triangle-occluder-rotated", "vega-room", "vega-room-no-blue"):
        assert name in r.stdout
    r = _run(["-m", "radiosity", "preview", "vega-room"], work, env)
    assert r.returncode == 0 and str(target) in r.stdout, r.stdout + r.stderr
    r = _run(["-m", "radiosity", "solve", "cornell-box", "--bf-eps", "1e-3", "--spp", "4", "--out", "o"], work, env)
    assert r.returncode == 0, r.stderr
    assert {p.name for p in (work / "o").iterdir()} == {".radiosity-run.json", "image.exr", "image.png", "mesh.ply",
                                                       "stats.json"}


@pytest.mark.parametrize("name", ["references", "comparisons", "scenes"])
def test_no_generic_top_level_name_is_claimed(name):
    """The repository's folders install under radiosity, not as top-level packages of their own."""
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert name not in cfg["packages"] and cfg["package-dir"][f"radiosity.{name}"] == name


def test_no_module_writes_another_objects_private_fields():
    """Derived data is kept by the object it belongs to (``Scene.memo``, ``Surface.memo``, or the
    class's own methods): no module assigns ``x._name = ...`` to an object other than ``self`` or
    ``cls`` (a cache written from outside is one its owner cannot see or invalidate)."""
    found = []
    for path in _modules().values():
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else (
                [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
            for t in targets:
                for sub in ast.walk(t):
                    if (isinstance(sub, ast.Attribute) and sub.attr.startswith("_") and not sub.attr.startswith("__")
                            and not (isinstance(sub.value, ast.Name) and sub.value.id in ("self", "cls"))):
                        found.append(f"{path.relative_to(ROOT)}:{sub.lineno}: {ast.unparse(sub)}")
    assert not found, "private fields written from outside their object:\n" + "\n".join(found)
