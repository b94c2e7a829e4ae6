"""``radiosity sweep SPEC.toml``: the cross product of scenes, variants, solver settings and seeds,
run on the executor, cached, gathered into one table and summarised.

A spec file (strict TOML; an unknown key is an error naming it)::

    name = "seeds"                       # optional, default: the file's stem
    scenes = ["triangle-occluder"]        # built-in names or scene files (relative to the spec)
    variants = ["uniform", "exact-dm"]    # names in the variants file, or meshers (default: all)
    variants_file = "my-variants.toml"   # optional (default: the built-in one)
    seeds = [0, 1, 2]                     # default [0]
    display = "quadratic"                 # optional
    path_tracing = [16, 64, 256]          # optional: plain and OIDN-denoised path tracing per scene and seed
    denoise = true                        # optional (default true): the denoised rows too

    [solver]                              # optional: each setting one value or a list (crossed)
    bf_eps = [1e-3, 3e-4]

**Table.** Every run is a row of ``results.parquet`` (Apache Parquet through pyarrow): one
typed, columnar file that pandas, polars and DuckDB (``SELECT * FROM 'results.parquet'``) read
directly, with no server or database file to keep consistent; ``results.csv`` holds the same rows.

**Cache.** Each task's result is kept in the cache folder (default ``out/cache``, shared by
all sweeps) under a key made of the scene's hash, the variant's mesher, options and solver
settings, the seed and display, the reference file's content hash and the code version (a hash
of the package's source and of the versions of Mitsuba, Dr.Jit, NumPy, SciPy and Triangle). A
rerun computes only the tasks whose key is not there, and says how many. A failed task is not
cached, so a rerun tries it again.

**Summary.** ``summary.md`` and ``summary.html``: per scene and variant, the mean and the
spread (standard deviation, minimum and maximum) over seeds of the main metrics, each beside the
uniform grid and path tracing of the same sweep; ``plots/<scene>.png``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import time
import tomllib
from pathlib import Path

import numpy as np

from radiosity.io.files import atomic_dir, atomic_path, check_output_folder
from radiosity.options import DEFAULT_DISPLAY

from . import registry

#: version of the cached records' layout (part of every key)
CACHE_LAYOUT = 1
DEFAULT_CACHE = Path("out") / "cache"

_SPEC_KEYS = {"name", "scenes", "variants", "variants_file", "seeds", "display", "path_tracing", "denoise",
              "solver"}


class SweepError(ValueError):
    """A sweep spec is invalid; the message names the file and the problem."""

    def __init__(self, path, problem):
        super().__init__(f"{path}: {problem}")


@dataclasses.dataclass
class Spec:
    name: str
    path: Path
    scenes: list  #: radiosity.scene.model.Scene
    variants: list  #: comparisons.variants.Variant, one per solver-setting point
    seeds: list
    display: str
    pt_spp: list
    denoise: bool
    variants_file: Path


# ----------------------------------------------------------------------------
# The spec
# ----------------------------------------------------------------------------

def _list_of(path, key, value, kind, check=None):
    vals = value if isinstance(value, list) else [value]
    if not vals:
        raise SweepError(path, f"{key!r} is an empty list")
    for v in vals:
        if not isinstance(v, kind) or isinstance(v, bool) and kind is not bool:
            raise SweepError(path, f"{key!r}: {v!r} is not a {getattr(kind, '__name__', kind)}")
        if check and not check(v):
            raise SweepError(path, f"{key!r}: {v!r} is out of range")
    if len(set(map(repr, vals))) != len(vals):
        raise SweepError(path, f"{key!r} lists a value twice")
    return vals


def load_spec(path, *, allow_outside=None):
    """Read and check a sweep spec (see the module's docstring), ``-> Spec``."""
    from radiosity.display.reconstruct import display_names
    from radiosity.scene.format import load_scene

    from .variants import DEFAULT_FILE, VariantError, _solver_schema, load_variants, select

    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(path, "no such file") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise SweepError(path, f"not valid TOML: {e}") from None
    bad = set(doc) - _SPEC_KEYS
    if bad:
        raise SweepError(path, f"unknown key(s) {', '.join(sorted(bad))} (allowed: {', '.join(sorted(_SPEC_KEYS))})")
    if "scenes" not in doc:
        raise SweepError(path, "needs 'scenes', a list of scene names or files")
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\ ") or name.startswith("."):
        raise SweepError(path, "'name' must be usable as a folder name (no spaces or slashes)")
    base = path.parent
    scenes = []
    for s in _list_of(path, "scenes", doc["scenes"], str):
        p = base / s
        scenes.append(load_scene(str(p) if p.suffix and p.exists() else s, allow_outside=allow_outside))
    if len({s.name for s in scenes}) != len(scenes):
        raise SweepError(path, "'scenes' names two scenes of the same name")
    vfile = base / doc["variants_file"] if "variants_file" in doc else DEFAULT_FILE
    variants, _ = load_variants(vfile)
    if "variants" in doc:
        try:
            variants = select(variants, _list_of(path, "variants", doc["variants"], str), vfile)
        except VariantError as e:
            raise SweepError(path, str(e)) from None
    seeds = _list_of(path, "seeds", doc.get("seeds", [0]), int, lambda v: 0 <= v < 2**31)
    display = doc.get("display", DEFAULT_DISPLAY)
    if display not in display_names():
        raise SweepError(path, f"'display' must be one of {', '.join(display_names())}, not {display!r}")
    pt = _list_of(path, "path_tracing", doc["path_tracing"], int, lambda v: 0 < v <= 1 << 16) \
        if doc.get("path_tracing") not in (None, []) else []
    denoise = doc.get("denoise", True)
    if not isinstance(denoise, bool):
        raise SweepError(path, "'denoise' must be true or false")
    solver = doc.get("solver", {})
    if not isinstance(solver, dict):
        raise SweepError(path, "'solver' must be a table")
    schema = {o.name: o for o in _solver_schema()}
    axes = []
    for k, v in solver.items():
        if k not in schema:
            raise SweepError(path, f"[solver]: unknown setting {k!r} (allowed: {', '.join(sorted(schema))})")
        vals = v if isinstance(v, list) else [v]
        try:
            axes.append([(k, schema[k].check(x)) for x in vals])
        except ValueError as e:
            raise SweepError(path, f"[solver]: {e}") from None
        if not vals:
            raise SweepError(path, f"[solver]: {k!r} is an empty list")
    points = [dict(p) for p in itertools.product(*axes)] if axes else [{}]
    expanded = []
    for v in variants:
        for p in points:
            suffix = ",".join(f"{k}={p[k]:g}" if isinstance(p[k], float) else f"{k}={p[k]}" for k in p)
            name_v = f"{v.name}[{suffix}]" if suffix else v.name
            expanded.append(dataclasses.replace(v, name=name_v, solver={**v.solver, **p}))
    return Spec(name, path, scenes, expanded, seeds, display, pt, denoise, Path(vfile))


# ----------------------------------------------------------------------------
# Keys
# ----------------------------------------------------------------------------

_code = {}


def code_version():
    """A hash of the package's source (every ``.py`` and ``.toml`` of radiosity and its
    subpackages) and of the versions of the libraries that shape the results
    (:data:`radiosity.runtime.backend.RESULT_LIBRARIES`)."""
    if "v" in _code:
        return _code["v"]
    import importlib

    from radiosity.runtime.backend import library_versions

    h = hashlib.sha256()
    # the folders installed as radiosity (with its subpackages at any depth) and the three installed
    # under it from folders of their own
    for pkg in ("radiosity", "radiosity.comparisons", "radiosity.references", "radiosity.scenes"):
        root = Path(importlib.import_module(pkg).__file__).parent
        for f in sorted(root.rglob("*")):
            if f.suffix in (".py", ".toml") and f.is_file() and "__pycache__" not in f.parts:
                h.update(f"{pkg}/{f.relative_to(root).as_posix()}\0".encode())
                h.update(f.read_bytes())
    for lib, v in library_versions().items():
        h.update(f"{lib}={v or 'none'}\0".encode())
    _code["v"] = h.hexdigest()[:16]
    return _code["v"]


def file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def task_key(inputs):
    """The cache key of a task's ``inputs`` (a JSON-able dict)."""
    text = json.dumps({"layout": CACHE_LAYOUT, **inputs}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class Cache:
    """Task results by key, one JSON file each (written whole or not at all)."""

    def __init__(self, root):
        self.root = Path(root)

    def _path(self, key):
        return self.root / key[:2] / f"{key}.json"

    def get(self, key):
        try:
            return json.loads(self._path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None  # absent, or unreadable: computed again

    def put(self, key, value):
        from radiosity.io.files import write_json

        write_json(self._path(key), value)


# ----------------------------------------------------------------------------
# Tasks
# ----------------------------------------------------------------------------

def variant_row(rec):
    """The table's columns of a :func:`comparisons.harness.run_variant` record: ``status``,
    ``error`` and every metric of :data:`comparisons.registry.SWEEP_COLUMNS` under its registry name."""
    row = {"status": rec["status"], "error": rec.get("error")}
    row.update({name: registry.number(rec, name) for name in registry.SWEEP_COLUMNS})
    return row


def sweep_variant_task(ctx, variant, seed, display, mitsuba_variant):
    """One variant of a sweep on a worker: its row (no error curve, no breakdown, no files)."""
    from .harness import _warm_once, run_variant

    _warm_once(ctx, mitsuba_variant)
    rec = run_variant(ctx, variant, seed=seed, sweep=(), breakdown="none", display=display,
                      mitsuba_variant=mitsuba_variant)
    return variant_row(rec)


def sweep_pt_task(ctx, spp, seed, denoise, mitsuba_variant):
    """Path tracing of a sweep on a worker: one row per sample count, plain and (with ``denoise``)
    denoised from the same renders."""
    from .pathtracing import path_tracing_points

    pts, _ = path_tracing_points(ctx, spp, range(len(spp)), seed=1000 + 7919 * seed,
                                 mitsuba_variant=mitsuba_variant, denoise=denoise)
    return [{"status": "ok", "error": None, "variant": "path-tracing+oidn" if kind == "denoised" else "path-tracing",
             "options": json.dumps({"denoise": kind == "denoised"}), "spp": p["spp"], "image_relmse": p["relmse"],
             "image_relmse_unbiased": p["relmse_unbiased"], "image_flip": p["flip"],
             "penumbra_relmse": p["penumbra_relmse"], "penumbra_relmse_unbiased": p["penumbra_relmse_unbiased"],
             "time_total_s": p["seconds"]}
            for kind in ("plain", "denoised") if pts[kind] is not None for p in pts[kind]]


# ----------------------------------------------------------------------------
# The sweep
# ----------------------------------------------------------------------------

#: the table's columns: what ran, then every metric of the registry's ``SWEEP_COLUMNS`` under its
#: registry name, then where and how it ran
COLUMNS = (["scene", "scene_hash", "variant", "mesher", "options", "solver", "seed", "spp", "status", "error"]
           + list(registry.SWEEP_COLUMNS) + ["task_wall_s", "cores", "host", "cached", "key"])


def run_sweep(spec, out_dir, *, executor=None, cache_dir=DEFAULT_CACHE, mitsuba_variant=None, log=None,
              progress=None, overwrite=False):
    """Run ``spec`` (:func:`load_spec`): only what the cache lacks; write the table and the summary.

    ``out_dir`` is checked before any work and written whole (:func:`radiosity.io.files.atomic_dir`: a
    folder holding files this project did not write is refused unless ``overwrite``).

    Returns
    -------
    dict
        ``rows`` (list of dicts, :data:`COLUMNS`), ``computed``, ``cached``, ``failed`` (task
        counts), ``files`` (written paths), ``seconds``.
    """
    from radiosity.references.render import default_reference_path

    from .executor import Executor, Task
    from .harness import _say

    t0 = time.perf_counter()
    check_output_folder(out_dir, overwrite=overwrite)
    log = log or _say
    cache = Cache(cache_dir)
    code = code_version()
    ex = Executor(workers=0) if executor is None else executor
    todo = []  # (key, inputs, meta, kind, scene, args)
    for scene in spec.scenes:
        ref_path = default_reference_path(scene)
        ref_digest = file_digest(ref_path) if ref_path.exists() else "missing"
        for seed in spec.seeds:
            for v in spec.variants:
                inputs = {"kind": "variant", "scene": scene.digest, "reference": ref_digest, "mesher": v.mesher,
                          "options": v.options, "solver": v.solver, "seed": seed, "display": spec.display,
                          "mitsuba_variant": mitsuba_variant, "code": code}
                meta = {"scene": scene.name, "scene_hash": scene.digest, "variant": v.name, "mesher": v.mesher,
                        "options": json.dumps(v.options, sort_keys=True),
                        "solver": json.dumps(v.solver, sort_keys=True),
                        "seed": seed, "spp": None}
                todo.append((task_key(inputs), inputs, meta, "variant", scene, (v, seed)))
            if spec.pt_spp:
                inputs = {"kind": "path_tracing", "denoise": spec.denoise, "scene": scene.digest,
                          "reference": ref_digest, "spp": spec.pt_spp, "seed": seed,
                          "mitsuba_variant": mitsuba_variant, "code": code}
                meta = {"scene": scene.name, "scene_hash": scene.digest, "variant": "path-tracing",
                        "mesher": "path-tracing", "solver": "{}", "seed": seed}
                todo.append((task_key(inputs), inputs, meta, "pt", scene, (spec.denoise, seed)))
    found = {k: cache.get(k) for k, *_ in todo}
    missing = [t for t in todo if found[t[0]] is None]
    log(f"[sweep] {spec.name}: {len(todo)} tasks, {len(todo) - len(missing)} in the cache ({cache.root}), "
        f"{len(missing)} to compute" + (f" on {ex.describe()}" if missing and not ex.local else ""))
    results = {}
    failed = 0
    if missing:
        from .harness import prepare

        ctxs = {}
        for scene in {id(t[4]): t[4] for t in missing}.values():
            log(f"[sweep] {scene.name}: loading the reference and rendering shadow masks")
            ctxs[scene.name] = ex.share(prepare(scene, variant=mitsuba_variant, warm=ex.local))
        tasks = []
        for key, _inputs, _meta, kind, scene, args in missing:
            c = ctxs[scene.name]
            if kind == "variant":
                v, seed = args
                tasks.append(Task(key, sweep_variant_task, (c, v, seed, spec.display, mitsuba_variant), cost=10.0))
            else:
                dn, seed = args
                tasks.append(Task(key, sweep_pt_task, (c, spec.pt_spp, seed, dn, mitsuba_variant), cost=30.0))
        outcomes = ex.run(tasks, label=f"sweep {spec.name}", progress=progress)
        for (key, inputs, meta, kind, _scene, _args), o in zip(missing, outcomes):
            task = {"task_wall_s": o.wall_s, "cores": o.cores, "host": o.host}
            if o.ok:
                rows = o.value if kind == "pt" else [o.value]
                entry = {"key": key, "inputs": inputs, "meta": meta, "task": task, "rows": rows}
                if all(r["status"] == "ok" for r in rows):
                    cache.put(key, entry)
                else:
                    failed += 1
                results[key] = (entry, False)
            else:
                failed += 1
                results[key] = ({"key": key, "meta": meta, "task": task,
                                 "rows": [{"status": "failed", "error": o.error}]}, False)
    for key, *_ in todo:
        if key not in results:
            results[key] = (found[key], True)
    rows = []
    for key, _inputs, meta, *_ in todo:
        entry, cached = results[key]
        for r in entry["rows"]:
            row = dict.fromkeys(COLUMNS)
            row.update(meta)
            row.update(r)
            row.update(entry.get("task") or {})
            row.update(cached=cached, key=key)
            rows.append(row)
    out_dir = Path(out_dir)
    with atomic_dir(out_dir, overwrite=overwrite, command="sweep") as stage:
        written = write_table(rows, stage)
        written += write_summary(spec, rows, stage, computed=len(missing), cached=len(todo) - len(missing))
    files = [out_dir / p.relative_to(stage) for p in written]
    secs = time.perf_counter() - t0
    log(f"[sweep] {spec.name}: computed {len(missing)} task(s) ({failed} failed), {len(todo) - len(missing)} "
        f"from the cache; {len(rows)} rows; {secs:.1f} s")
    return {"rows": rows, "computed": len(missing), "cached": len(todo) - len(missing), "failed": failed,
            "files": files, "seconds": secs}


def write_table(rows, out_dir):
    """``results.parquet`` and ``results.csv`` (each written whole or not at all)."""
    import csv

    import pyarrow as pa
    import pyarrow.parquet as pq

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    types = {"seed": pa.int64(), "spp": pa.int64(), "cores": pa.int64(), "cached": pa.bool_()}
    for c in ("scene", "scene_hash", "variant", "mesher", "options", "solver", "status", "error", "host", "key"):
        types[c] = pa.string()
    schema = pa.schema([(c, types.get(c, pa.float64())) for c in COLUMNS])
    table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows], schema=schema)
    with atomic_path(out_dir / "results.parquet") as tmp:
        pq.write_table(table, tmp)
    with atomic_path(out_dir / "results.csv") as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, COLUMNS)
            w.writeheader()
            w.writerows({c: r.get(c) for c in COLUMNS} for r in rows)
    return [out_dir / "results.parquet", out_dir / "results.csv"]


#: the summary's metrics: (column, header)
SUMMARY_METRICS = [(name, registry.METRICS[name].header + (f" ({registry.METRICS[name].unit})"
                                                          if registry.METRICS[name].unit else ""))
                   for name in ("penumbra_relmse_unbiased", "penumbra_relmse", "image_relmse_unbiased", "image_flip",
                                "boundary_hd95_px", "elements", "time_total_s")]


def summarise(rows):
    """Per (scene, variant, spp): count of seeds and, per metric, mean, sd, min, max.

    Returns
    -------
    list of dict
        ``scene``, ``variant``, ``spp``, ``seeds``, ``failed``, and ``<metric>`` ->
        {``mean``, ``sd``, ``min``, ``max``} (sd with n - 1; 0 for one seed).
    """
    groups = {}
    for r in rows:
        groups.setdefault((r["scene"], r["variant"], r.get("spp")), []).append(r)
    out = []
    for (scene, variant, spp), rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        g = {"scene": scene, "variant": variant, "spp": spp, "mesher": rs[0]["mesher"], "seeds": len(ok),
             "failed": len(rs) - len(ok), "errors": sorted({r["error"] for r in rs if r["status"] != "ok"})}
        for col, _ in SUMMARY_METRICS:
            vals = np.array([r[col] for r in ok if r.get(col) is not None], dtype=float)
            vals = vals[np.isfinite(vals)]
            if len(vals):
                g[col] = {"mean": float(vals.mean()), "sd": float(vals.std(ddof=1)) if len(vals) > 1 else 0.0,
                          "min": float(vals.min()), "max": float(vals.max())}
        out.append(g)
    return out


def _cell(m, name):
    """A summary cell: mean, and where the seeds differ, the standard deviation and [min, max], in the
    metric's own format."""
    if not m:
        return "\u2013"
    fmt = registry.METRICS[name].fmt

    def f(v):
        return registry.fmt_value(v, fmt)

    if m["sd"] == 0 and m["min"] == m["max"]:
        return f(m["mean"])
    return f"{f(m['mean'])} \u00b1 {registry.fmt_value(m['sd'], 'sci' if fmt == 'sci' else fmt)} " \
           f"[{f(m['min'])}, {f(m['max'])}]"


def _label(g):
    return g["variant"] + (f" @ {g['spp']} spp" if g.get("spp") is not None else "")


SUMMARY_NOTE = ("Each cell: mean \u00b1 standard deviation [min, max] over the seeds. The uniform grid and path "
                "tracing of the same sweep are in the same table; 'vs uniform' is the variant's mean penumbra "
                "relMSE (the reference's noise removed) over the uniform grid's with the same solver settings "
                "(below 1 the variant is better).")


def summary_intro(spec, computed, cached):
    return (f"{len(spec.scenes)} scene(s), {len(spec.variants)} variant setting(s), seeds {spec.seeds}"
            + (f", path tracing at {spec.pt_spp} spp" + (" (plain and OIDN-denoised)" if spec.denoise else "")
               if spec.pt_spp else "") + f". This run computed {computed} task(s); {cached} came from the cache.")


def summary_sections(spec, groups):
    """One section per scene: ``{"title", "columns", "rows", "plot"}``; ``columns`` are
    :func:`comparisons.pages.column` mappings, ``rows`` lists of cell texts."""
    from .pages import column, metric_column

    out = []
    for scene in spec.scenes:
        gs = [g for g in groups if g["scene"] == scene.name]
        base = {}
        for g in gs:
            if g["mesher"] == "uniform" and "penumbra_relmse_unbiased" in g:
                base[g["variant"].replace("uniform", "", 1)] = g["penumbra_relmse_unbiased"]["mean"]
        cols = ([column("variant", "the variant setting (and path tracing's sample count)"),
                 column("seeds", "seeds that ran (and how many failed)")]
                + [metric_column(name) for name, _ in SUMMARY_METRICS]
                + [metric_column("penumbra_vs_uniform", "vs uniform")])
        rows = []
        for g in gs:
            if not g["seeds"]:
                rows.append([_label(g), "0", "failed: " + "; ".join(g["errors"])] + [""] * len(SUMMARY_METRICS))
                continue
            ratio = "\u2013"
            suffix = g["variant"].split("[", 1)[1] if "[" in g["variant"] else None
            b = base.get(f"[{suffix}]" if suffix else "")
            if g["mesher"] not in ("uniform", "path-tracing") and b and "penumbra_relmse_unbiased" in g:
                ratio = registry.fmt_value(g["penumbra_relmse_unbiased"]["mean"] / b, "f2")
            fail = f" ({g['failed']} failed)" if g["failed"] else ""
            rows.append([_label(g), f"{g['seeds']}{fail}"] + [_cell(g.get(c), c) for c, _ in SUMMARY_METRICS]
                        + [ratio])
        out.append({"title": scene.name, "columns": cols, "rows": rows, "plot": f"plots/{scene.name}.png"})
    return out


def summary_markdown(spec, groups, computed, cached):
    from .report import _md_text

    lines = [f"# Sweep {spec.name}", "", summary_intro(spec, computed, cached), "", SUMMARY_NOTE, ""]
    for sec in summary_sections(spec, groups):
        heads = [c["header"] + (f" ({c['unit']})" if c["unit"] else "") for c in sec["columns"]]
        lines += [f"## {sec['title']}", "", "| " + " | ".join(heads) + " |",
                  "|---" * len(sec["columns"]) + "|"]
        lines += ["| " + " | ".join(_md_text(c) for c in row) + " |" for row in sec["rows"]]
        lines += ["", f"![{sec['title']}]({sec['plot']})", ""]
    return "\n".join(lines) + "\n"


def plot_scene(groups, scene_name, path):
    from .plots import _plt, _save, _style

    plt = _plt()
    gs = [g for g in groups if g["scene"] == scene_name and "penumbra_relmse_unbiased" in g]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    n = 0
    for g in gs:
        if g["mesher"] == "path-tracing":
            continue
        m, t = g["penumbra_relmse_unbiased"], g.get("time_total_s")
        axes[0].errorbar([n], [m["mean"]], yerr=[[m["mean"] - m["min"]], [m["max"] - m["mean"]]], fmt="o",
                         capsize=3, **{"color": _style(n)["color"]})
        if t:
            axes[1].errorbar([t["mean"]], [m["mean"]], xerr=[[t["mean"] - t["min"]], [t["max"] - t["mean"]]],
                             yerr=[[m["mean"] - m["min"]], [m["max"] - m["mean"]]], label=g["variant"], capsize=3,
                             **_style(n))
        n += 1
    names = [g["variant"] for g in gs if g["mesher"] != "path-tracing"]
    axes[0].set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
    for pt_name, style in (("path-tracing", "k^--"), ("path-tracing+oidn", "ks-")):
        pts = sorted((g["time_total_s"]["mean"], g["penumbra_relmse_unbiased"]["mean"]) for g in gs
                     if g["variant"] == pt_name and g.get("time_total_s"))
        if pts:
            axes[1].plot(*zip(*pts), style, label=pt_name, ms=5)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("penumbra relMSE \u2212 var(ref) (mean, min to max over seeds)")
    axes[0].set_title(f"{scene_name}: penumbra relMSE per variant")
    axes[1].set_xscale("log")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("seconds")
    axes[1].set_ylabel("penumbra relMSE")
    axes[1].set_title("error against time")
    if axes[1].get_legend_handles_labels()[0]:
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    _save(fig, path)


def write_summary(spec, rows, out_dir, *, computed, cached):
    """``summary.md``, ``summary.html``, ``summary.json`` and ``plots/<scene>.png``."""
    from radiosity.io.files import write_json

    out_dir = Path(out_dir)
    groups = summarise(rows)
    files = []
    for scene in spec.scenes:
        p = out_dir / "plots" / f"{scene.name}.png"
        plot_scene(groups, scene.name, p)
        files.append(p)
    md = summary_markdown(spec, groups, computed, cached)
    write_json(out_dir / "summary.json", {"sweep": spec.name, "computed": computed, "cached": cached,
                                          "groups": groups})
    with atomic_path(out_dir / "summary.md") as tmp:
        Path(tmp).write_text(md, encoding="utf-8")
    from .pages import render

    page = render("summary.html.j2", title=f"Sweep {spec.name}", intro=[summary_intro(spec, computed, cached),
                                                                      SUMMARY_NOTE],
                  sections=summary_sections(spec, groups), verdict=[], items=[])
    with atomic_path(out_dir / "summary.html") as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return files + [out_dir / "summary.md", out_dir / "summary.html", out_dir / "summary.json"]
