"""The ``radiosity`` command: a thin layer of subcommands over library calls."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
from pathlib import Path

from radiosity.runtime.interrupts import Interrupted, deliver, quiet_unraisable, settle


def _resolution(text):
    from radiosity.runtime.resources import MAX_RENDER_SAMPLES

    try:
        w, h = (int(x) for x in text.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None
    if w * h > MAX_RENDER_SAMPLES:
        raise argparse.ArgumentTypeError(f"{w} x {h} is {w * h:,} pixels, over the {MAX_RENDER_SAMPLES:,} samples "
                                         f"Mitsuba renders at once")
    return (w, h)


def cmd_scenes(args):
    from radiosity.scene.format import builtin_scenes, load_scene

    for name in builtin_scenes():
        s = load_scene(name)
        print(f"{name:28s} {len(s.surfaces):3d} polygons  {len(s.emitters)} emitter(s)  hash {s.digest}  "
              f"{s.description[:60]}")
    return 0


def cmd_check(args):
    from radiosity.scene.format import load_scene
    from radiosity.scene.lighting import check_lit

    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    check_lit(s)
    info = s.summary()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    lo, hi = info["bbox"]
    print(f"scene      {info['scene']}  ({info['file']})")
    print(f"polygons   {info['polygons']}")
    print(f"emitters   {len(info['emitters'])}: {', '.join(info['emitters'])}")
    print(f"total area {info['total_area']:.6g}")
    print(f"bbox       [{', '.join(f'{x:.6g}' for x in lo)}] .. [{', '.join(f'{x:.6g}' for x in hi)}]")
    print(f"hash       {info['hash']}")
    return 0


def cmd_reference(args):
    from radiosity.comparisons.masks import shadow_masks
    from radiosity.options import OptionError
    from radiosity.references.render import DEFAULT_PASSES, valid_sample_count, write_reference
    from radiosity.runtime.resources import check_render
    from radiosity.scene.format import load_scene

    for flag, v in (("--spp", args.spp), ("--passes", args.passes)):
        _check_positive(flag, v)
    if args.until is not None and not 0 < args.until < 1:
        raise OptionError("reference", "--until", f"must be in (0, 1), got {args.until}")
    passes = args.passes or DEFAULT_PASSES
    given = "--passes" if args.passes else f"--passes (default {DEFAULT_PASSES})"
    if passes < 2:
        raise OptionError("reference", "--passes", f"must be at least 2 (the variance comes from the passes' "
                                                   f"spread), got {passes}")
    if args.spp // passes < 1:
        raise OptionError("reference", given, f"must be at most --spp ({args.spp})")
    if args.spp % passes:
        raise OptionError("reference", given, f"must divide --spp ({args.spp} is not a multiple of {passes})")
    if not valid_sample_count(args.sampler, args.spp // passes):
        raise OptionError("reference", "--spp", f"/ {given} is {args.spp // passes} samples per pass, which the "
                                                f"{args.sampler} sampler cannot render exactly (squares for "
                                                "stratified, a x b grids with a the root rounded down for multijitter, "
                                                "primes squared for orthogonal, powers of four for ldsampler)")
    if args.until_penumbra is not None and not args.until_penumbra > 0:
        raise OptionError("reference", "--until-penumbra", f"must be positive, got {args.until_penumbra}")
    if not (0 <= args.seed and (args.seed + 1) * passes <= 2**32):
        raise OptionError("reference", "--seed", f"must be 0 or more with (seed + 1) x passes under 2^32 (pass k "
                                                 f"renders with Mitsuba's 32-bit seed seed x passes + k), got "
                                                 f"{args.seed}")
    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    w, h = args.resolution or s.camera.resolution
    check_render(w, h, args.spp // passes, f"scene {s.name!r}: the reference")
    pen = None  # the penumbra's pixels, for the noise figure (the masks are the camera's resolution)
    if args.resolution is None or tuple(args.resolution) == tuple(s.camera.resolution):
        masks = shadow_masks(s, variant=args.variant)
        pen = masks.any_penumbra if masks.penumbra else None
    if args.until_penumbra is not None and pen is None:
        raise OptionError("reference", "--until-penumbra", "needs the scene's own resolution and a penumbra in view")
    path, meta = write_reference(s, args.out, spp=args.spp, passes=passes, seed=args.seed,
                                 resolution=args.resolution, variant=args.variant, until=args.until,
                                 sampler=args.sampler, until_penumbra=args.until_penumbra, penumbra=pen)
    e, nz = meta["rel_stderr"], meta["noise"]
    pen_noise = "no penumbra" if nz["penumbra"] is None else f"penumbra {nz['penumbra']:.2e}"
    print(f"wrote {path} (+ .json, .png): {meta['resolution'][0]}x{meta['resolution'][1]}, {meta['spp']} spp "
          f"({meta['sampler']}) in {meta['passes']} passes, "
          f"{meta['render_time_s']} s; relative standard error: image mean {e['image_mean']:.2e}, "
          f"lit-region mean {e['lit_mean']:.2e}, lit pixel median {e['lit_pixel_median']:.2e}; noise in relMSE "
          f"units: image {nz['image']:.2e}, {pen_noise}")
    return 0


def cmd_export(args):
    from radiosity.io.files import check_output
    from radiosity.scene.format import load_scene
    from radiosity.scene.mitsuba_scene import export_xml

    _check_positive("--spp", args.spp)
    check_output(args.mitsuba_xml, kind="file", suffix=".xml")
    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    p = export_xml(s, args.mitsuba_xml, spp=args.spp)
    print(f"wrote {p} and its meshes in {p.parent / (p.stem + '_meshes')}")
    return 0


def cmd_import(args):
    from radiosity.io.files import atomic_path, check_output
    from radiosity.scene.files import SceneError
    from radiosity.scene.format import load_scene, parse_scene
    from radiosity.scene.importer import import_scene, to_toml

    check_output(args.out, kind="file", suffix=".toml")
    allow = args.allow_outside_files or os.environ.get("RADIOSITY_ALLOW_OUTSIDE_FILES", "") not in ("", "0")
    data, notes = import_scene(args.file, allow_outside=allow, approximate_materials=args.approximate_materials)
    scene = parse_scene(data, args.file)  # every check before anything is written
    text = to_toml(data, header=f"Imported from {Path(args.file).name} by radiosity import.")
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    back = load_scene(args.out)
    if back.digest != scene.digest:
        raise SceneError(args.out, None, f"written scene hash {back.digest} differs from the import's {scene.digest}")
    for n in notes:
        print(f"radiosity: note: {n}", file=sys.stderr)
    print(f"wrote {args.out}: {len(scene.surfaces)} polygons, {len(scene.materials)} materials, "
          f"{len(scene.emitters)} emitter(s), hash {scene.digest}")
    return 0


def cmd_preview(args):
    """Print where the committed reference preview of a scene is, checking it is current."""
    from radiosity.references.render import load_reference
    from radiosity.scene.format import load_scene

    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    ref = load_reference(s)
    e = ref.meta["rel_stderr"]
    print(f"{s.name}: reference {ref.path} (preview {ref.path.with_suffix('.png')}), "
          f"{ref.meta['spp']} spp, relative standard error of the lit-region mean {e['lit_mean']:.1e}")
    return 0


def cmd_solve(args):
    from radiosity.io.files import check_output_folder
    from radiosity.pipeline import run, summary, write
    from radiosity.runtime.backend import require_vectorised
    from radiosity.runtime.resources import check_render
    from radiosity.scene.format import load_scene
    from radiosity.scene.lighting import check_lit

    opts = _solve_options(args)
    require_vectorised(opts.variant, "solve --variant")
    mopts = _mesher_options(args)
    _check_positive("--spp", args.spp)
    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    check_lit(s)
    check_render(*s.camera.resolution, args.spp, f"scene {s.name!r}: the display render")
    out = check_output_folder(args.out or Path("out") / f"{s.name}-{args.mesher}", overwrite=args.overwrite)
    res = run(s, args.mesher, mesher_options=mopts, options=opts, display=args.display, spp=args.spp)
    write(res, out, overwrite=args.overwrite)
    print(summary(res.stats))
    print(f"wrote {out}/image.exr, image.png, mesh.ply, stats.json")
    return 0


def cmd_mesh(args):
    """Draw each surface's initial mesh (the mesher's leaves) with its shadows, as SVG and PNG."""
    from radiosity.io.files import atomic_dir, check_output_folder
    from radiosity.meshers import build_mesh
    from radiosity.options import OptionError
    from radiosity.scene.format import load_scene
    from radiosity.visibility.shadows import cluster_emitters

    mopts = _mesher_options(args)
    if not MIN_DRAWING <= args.size <= MAX_DRAWING:
        raise OptionError("mesh", "--size", f"must be {MIN_DRAWING} to {MAX_DRAWING} pixels, got {args.size}")
    s = load_scene(args.scene, allow_outside=args.allow_outside_files or None)
    names = [x.name for x in s.surfaces]
    if args.surface is not None and args.surface not in names:
        raise OptionError("mesh", "--surface", f"names no surface of scene {s.name!r}: {args.surface!r} "
                                               f"(surfaces: {', '.join(names)})")
    final = check_output_folder(args.out, overwrite=args.overwrite)
    res = build_mesh(s, args.mesher, **mopts)
    clusters = cluster_emitters(s)
    todo = [names.index(args.surface)] if args.surface is not None else range(len(s.surfaces))
    with atomic_dir(final, overwrite=args.overwrite, command="mesh") as tmp:
        _draw_meshes(s, res, clusters, todo, args, Path(tmp), final)
    return 0


#: the sides of a mesh drawing, pixels
MIN_DRAWING, MAX_DRAWING = 16, 8192


def _draw_meshes(s, res, clusters, todo, args, out, final):
    from radiosity.display import drawing

    entries, taken = [], set()
    for r in todo:
        d = drawing.surface_drawing(s, res, r, clusters=clusters)
        if args.surface is None and not drawing.worth_drawing(d):
            continue
        stem = drawing.file_stem(d["surface"], taken)
        taken.add(stem)
        drawing.write_svg(d, out / f"{stem}.svg", args.size)
        drawing.to_png(d, out / f"{stem}.png", args.size)
        angle = "-" if d["min_angle"] is None else f"{d['min_angle']:.1f} deg"
        print(f"wrote {final / stem}.png (+ .svg): {d['surface']}, {d['n_elements']} elements, "
              f"smallest angle {angle}")
        entries.append((f"{stem}.png", " \u2014 ".join(d["title"])))
    if args.surface is None:
        drawing.write_index(out / "index.html", entries, title=f"{s.name}: {args.mesher} meshes")
        print(f"wrote {final / 'index.html'} ({len(entries)} surfaces)")


def executor_from(args):
    """The :class:`~radiosity.comparisons.executor.Executor` of ``--workers`` / ``--scheduler``."""
    from radiosity.comparisons.executor import Executor

    _check_nonnegative("--workers", args.workers)
    if args.workers is not None and args.scheduler:
        from radiosity.options import OptionError

        raise OptionError("command line", "--workers", "give either --workers or --scheduler, not both")
    if args.cores_per_worker is not None and args.cores_per_worker < 1:
        from radiosity.options import OptionError

        raise OptionError("command line", "--cores-per-worker", f"must be 1 or more, not {args.cores_per_worker}")
    return Executor(workers=args.workers, scheduler=args.scheduler, cores_per_worker=args.cores_per_worker)


def cmd_compare(args):
    """Solve a scene with every variant, score each against the reference, write the report."""
    from radiosity.comparisons.harness import DEFAULT_PT_SPP, DEFAULT_SEEDS, compare
    from radiosity.comparisons.pathtracing import pt_sampler
    from radiosity.comparisons.report import markdown
    from radiosity.comparisons.variants import DEFAULT_FILE, load_variants, select
    from radiosity.io.files import check_output_folder
    from radiosity.options import OptionError
    from radiosity.references.render import load_reference, load_user_reference, valid_sample_count
    from radiosity.runtime.backend import require_vectorised
    from radiosity.runtime.resources import check_render
    from radiosity.scene.format import load_scene
    from radiosity.scene.lighting import check_lit

    require_vectorised(args.variant, "compare --variant")
    if args.suite and args.scene is not None:
        raise OptionError("compare", "--suite", f"runs the suite's own scenes; leave out the scene ({args.scene!r})")
    if not args.suite and args.scene is None:
        raise OptionError("compare", "scene", "give a scene, or --suite for the scene suite")
    if args.suite and args.thresholds is not None:
        raise OptionError("compare", "--thresholds", "holds one scene's limits; give the scene, not --suite")
    if args.suite and args.reference is not None:
        raise OptionError("compare", "--reference", "scores one scene; the suite uses each scene's committed one")
    if args.suite:
        from radiosity.comparisons.suite import suite_scenes
        scenes = [load_scene(n) for n in suite_scenes()]
    else:
        scenes = [load_scene(args.scene, allow_outside=args.allow_outside_files or None)]
    for s in scenes:
        check_lit(s)
    vfile = args.variants or DEFAULT_FILE
    variants, default_variant = load_variants(vfile)
    if args.meshers:
        variants = select(variants, [x.strip() for x in args.meshers.split(",") if x.strip()], vfile)
    # the references first: a missing or stale one is refused before any cluster starts
    refs = [load_user_reference(scenes[0], args.reference)] if args.reference else [load_reference(s) for s in scenes]
    pt = DEFAULT_PT_SPP if args.pt_spp is None else args.pt_spp
    for s in scenes:
        for n in [16, *pt]:  # the display render's, and each path-tracing point's samples per pixel
            check_render(*s.camera.resolution, n, f"scene {s.name!r}: the render at {n} spp")
    s = scenes[0]
    default_out = Path("out") / ("compare-suite" if args.suite else f"compare-{s.name}")
    out = check_output_folder(args.out or default_out, overwrite=args.overwrite)
    if args.seed is not None and args.seeds is not None:
        raise OptionError("compare", "--seed", "give either --seed (one seed) or --seeds (several), not both")
    seeds = list(args.seeds) if args.seeds else [args.seed] if args.seed is not None else list(DEFAULT_SEEDS)
    if len(set(seeds)) != len(seeds) or any(x < 0 or x >= 2**32 for x in seeds):
        raise OptionError("compare", "--seeds", f"must be distinct integers in [0, 2^32), got {seeds}")
    sampler = pt_sampler()
    bad = [n for n in pt if not valid_sample_count(sampler, n)]
    if bad:
        raise OptionError("compare", "--pt-spp", f"{', '.join(map(str, bad))} spp: the path tracer's {sampler} "
                                                 "sampler renders exact grids only (1, 4, 16, 64, 256, 1024, ...)")
    thresholds = None
    if args.thresholds is not None:
        from radiosity.comparisons.thresholds import load_thresholds

        t_scene, t_variant, limits = load_thresholds(args.thresholds)
        if t_scene != s.name:
            raise OptionError("compare", "--thresholds", f"{args.thresholds} holds limits for scene {t_scene!r}, "
                                                         f"not {s.name!r}")
        t_variant = t_variant or default_variant
        if t_variant not in [v.name for v in variants]:
            raise OptionError("compare", "--thresholds", f"{args.thresholds} holds variant {t_variant!r}, which "
                                                         f"this comparison does not run (--meshers)")
        thresholds = (t_variant, limits, args.thresholds)
    kw = dict(pt_spp=pt, sweep=args.sweep, seeds=seeds, mitsuba_variant=args.variant, display=args.display,
              variants_file=vfile, breakdown=args.breakdown, denoise=not args.no_denoise,
              default_variant=default_variant)
    if args.suite:
        from radiosity.comparisons.suite import markdown as suite_markdown
        from radiosity.comparisons.suite import run_suite
        with executor_from(args) as ex:
            res = run_suite([x.name for x in scenes], variants, out, overwrite=args.overwrite, executor=ex,
                            references=refs, **kw)
        print(suite_markdown(res["summary"], res["rows"]))
        failed = [r["scene"] for r in res["rows"] if r.get("error")]
        print(f"wrote {out}/summary.html, summary.json, summary.md and a report per scene ({len(scenes)} scenes)"
              + (f"; FAILED: {', '.join(failed)}" if failed else ""))
        return 1 if failed else 0
    with executor_from(args) as ex:
        data = compare(s, variants, out, executor=ex, reference=refs[0], overwrite=args.overwrite,
                       thresholds=thresholds, **kw)
    print(markdown(data))
    failed = [r["name"] for r in data["variants"] if r["status"] != "ok"]
    print(f"wrote {out}/report.html, report.json, report.md ({len(data['variants'])} variants, "
          f"{data['time_s']['total']:.1f} s)" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    if failed:
        return 1
    th = data.get("thresholds")
    if th and not th["passed"]:
        bad = [r["metric"] for r in th["results"] if not r["passed"]]
        print(f"radiosity: thresholds broken ({args.thresholds}): {', '.join(bad)}; see {out}/thresholds.xml",
              file=sys.stderr)
        return 3
    return 0


def cmd_sweep(args):
    """Run a sweep spec: scenes x variants x solver settings x seeds, cached; write the table and summary."""
    from radiosity.comparisons.sweep import DEFAULT_CACHE, load_spec, run_sweep
    from radiosity.io.files import check_output_folder
    from radiosity.runtime.backend import require_vectorised

    require_vectorised(args.variant, "sweep --variant")
    spec = load_spec(args.spec, allow_outside=args.allow_outside_files or None)
    out = check_output_folder(args.out or Path("out") / f"sweep-{spec.name}", overwrite=args.overwrite)
    with executor_from(args) as ex:
        res = run_sweep(spec, out, executor=ex, cache_dir=args.cache or DEFAULT_CACHE, mitsuba_variant=args.variant,
                        overwrite=args.overwrite)
    print(f"wrote {out}/results.parquet (and .csv), summary.md, summary.html: {len(res['rows'])} rows; "
          f"{res['computed']} task(s) computed, {res['cached']} from the cache"
          + (f"; {res['failed']} FAILED" if res["failed"] else ""))
    return 1 if res["failed"] else 0


DIFF_METRICS = ("rmse", "relmse", "mape", "flip", "ssim")


def cmd_diff(args):
    """Compare two images (like pbrt-v4's ``imgtool diff``)."""
    from radiosity.comparisons import metrics as M
    from radiosity.io.files import ImageError, MissingLayerError, read_exr, write_png

    ref = read_exr(args.reference)
    test = read_exr(args.test)
    if ref.shape != test.shape:
        raise ImageError(f"{args.reference} is {ref.shape[1]}x{ref.shape[0]} but {args.test} is "
                         f"{test.shape[1]}x{test.shape[0]}")
    names = args.metric or list(DIFF_METRICS)
    try:
        variance = read_exr(args.reference, "variance.RGB")  # a reference of this project's store
    except MissingLayerError:
        variance = None
    try:
        params = M.flip_parameters(ref) if ("flip" in names or args.heatmap) else None
        out = {}
        for n in names:
            out[n] = M.flip(ref, test, parameters=params) if n == "flip" else getattr(M, n)(ref, test)
        if variance is not None and variance.shape == ref.shape:
            out["mse_unbiased"] = M.mse_unbiased(ref, test, variance=variance)
            out["relmse_unbiased"] = M.relmse_unbiased(ref, test, variance=variance)
        if args.heatmap:
            _, col = M.flip_map(ref, test, parameters=params)
            write_png(args.heatmap, col)
    except ValueError as e:  # non-finite pixels, a black reference
        raise ImageError(f"{args.reference} against {args.test}: {e}") from None
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for n, v in out.items():
            print(f"{n:8s} {v:.6g}")
        if args.heatmap:
            print(f"wrote {args.heatmap} (HDR-FLIP error map)")
    return 0


def _check_nonnegative(flag, value):
    from radiosity.options import OptionError

    if value is not None and value < 0:
        raise OptionError("command line", flag, f"must be 0 (in this process) or more, got {value}")


def _check_positive(flag, value):
    from radiosity.options import OptionError

    if value is not None and value <= 0:
        raise OptionError("command line", flag, f"must be a positive integer, got {value}")


def _seed_list(text):
    """An argparse type: a comma-separated list of seeds (integers)."""
    try:
        out = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not out:
        raise argparse.ArgumentTypeError("expected at least one seed")
    return out


def _positive_list(kind):
    """An argparse type: a comma-separated list of positive numbers (``''``: none)."""
    def parse(text):
        out = []
        for x in (t.strip() for t in text.split(",")):
            if not x:
                continue
            try:
                v = kind(x)
            except ValueError:
                raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}") from None
            if not v > 0:
                raise argparse.ArgumentTypeError(f"expected positive numbers, got {x!r}")
            out.append(v)
        return tuple(out)
    return parse


def _option_type(opt):
    """An argparse type that parses and checks a value of :class:`~radiosity.options.Option` ``opt``."""
    from radiosity.options import OptionError

    def parse(text):
        try:
            return opt.parse(text)
        except OptionError as e:
            raise argparse.ArgumentTypeError(f"{e.problem}") from None
    parse.__name__ = opt.type.__name__
    parse.option = opt  # the schema behind the flag (the command-line fuzzer draws from it)
    return parse


def _add_options(parser, options):
    """Flags for :class:`~radiosity.options.Option` objects (default None: the schema's default applies)."""
    for o in options:
        text = f"{o.help} ({o.describe()}" + (f"; default {o.default!r})" if o.default is not None else ")")
        if o.type is bool:
            parser.add_argument(o.flag, action=argparse.BooleanOptionalAction, default=None, help=text)
        else:
            parser.add_argument(o.flag, type=_option_type(o), default=None, metavar=o.name.upper(), help=text)


def _solver_schema(names=None):
    from radiosity.options import options_of
    from radiosity.solver.options import SolveOptions

    return [o for o in options_of(SolveOptions) if names is None or o.name in names]


def _solve_options(args):
    """The :class:`~radiosity.solver.options.SolveOptions` of the flags given (checked)."""
    from radiosity.solver.options import SolveOptions

    given = {o.name: getattr(args, o.name) for o in _solver_schema() if getattr(args, o.name, None) is not None}
    return SolveOptions(**given)


def _mesher_options(args):
    """``--mesher-option KEY=VALUE`` pairs, parsed and checked by the mesher's schema."""
    from radiosity.meshers import get_mesher, mesher_options
    from radiosity.options import OptionError

    m = get_mesher(args.mesher)
    out = {}
    where = f"--mesher-option (mesher {m.name!r})"
    for kv in args.mesher_option or []:
        if "=" not in kv:
            raise OptionError(where, kv, "must be given as KEY=VALUE")
        k, v = kv.split("=", 1)
        k = k.strip().replace("-", "_")
        if k in out:
            raise OptionError(where, k, "is given twice")
        out[k] = m.option(k).parse(v, where)
    return mesher_options(m.name, out, where)


def _add_executor_flags(sp):
    sp.add_argument("--workers", type=int, default=None, metavar="N",
                    help="worker processes of the local Dask cluster (default: the usable cores divided by "
                         "--cores-per-worker; 0: run in this process, no cluster)")
    sp.add_argument("--cores-per-worker", type=int, default=None, metavar="K",
                    help="cores each worker's tasks run on, the same for every task whatever the number of workers "
                         "(default 1 on the local cluster; on a --scheduler cluster each machine's cores split "
                         "evenly among its workers)")
    sp.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on an existing Dask cluster instead (e.g. tcp://host:8786)")


def _add_overwrite_flag(sp):
    sp.add_argument("--overwrite", action="store_true",
                    help="write into an --out folder that holds files this project did not write: this run's files "
                         "go beside them (they are never removed; without the flag such a folder is refused)")


def build_parser():
    from radiosity.references.render import DEFAULT_SPP as DEFAULT_REF_SPP
    from radiosity.references.render import SAMPLER as REF_SAMPLER
    from radiosity.references.render import SAMPLERS as REF_SAMPLERS

    p = argparse.ArgumentParser(prog="radiosity", description=__doc__)
    p.add_argument("--allow-outside-files", action="store_true",
                   help="let a scene's mesh files lie outside the scene file's folder (by default a scene may only "
                        "read files under its own folder; also RADIOSITY_ALLOW_OUTSIDE_FILES=1)")
    sub = p.add_subparsers(dest="command", required=True)

    sp = sub.add_parser("scenes", help="list the built-in scenes")
    sp.set_defaults(func=cmd_scenes)

    sp = sub.add_parser("check", help="validate a scene and print a summary")
    sp.add_argument("scene", help="built-in scene name or path to a .toml file")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.set_defaults(func=cmd_check)

    sp = sub.add_parser("reference", help="path-trace a reference image with Mitsuba 3")
    sp.add_argument("scene")
    sp.add_argument("--spp", type=int, default=DEFAULT_REF_SPP, help=f"samples per pixel (default {DEFAULT_REF_SPP})")
    sp.add_argument("--passes", type=int, default=None,
                    help="independent passes of spp / passes samples each, for the variance (default 16); an "
                         "interrupted render resumes from its last pass when run again with the same settings")
    sp.add_argument("--sampler", choices=REF_SAMPLERS, default=REF_SAMPLER,
                    help=f"Mitsuba's pixel sampler (default {REF_SAMPLER}, which measured best; spp / passes must be "
                         "a count it renders exactly)")
    sp.add_argument("--until", type=float, default=None, metavar="REL",
                    help="stop early, after at least 16 passes, once the median relative standard error of the "
                         "lit pixels is at most REL (e.g. 0.005)")
    sp.add_argument("--until-penumbra", type=float, default=None, metavar="RELVAR",
                    help="stop early, after at least 16 passes, once the reference's noise over the penumbra (in "
                         "the comparisons' relMSE units) is at most RELVAR (e.g. 2e-6); with --until, both")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--resolution", type=_resolution, default=None, help="WIDTHxHEIGHT (default: the scene camera's)")
    sp.add_argument("--variant", default=None, help="Mitsuba variant (default llvm_ad_rgb)")
    sp.add_argument("--out", type=Path, default=None, help="output EXR (default references/store/SCENE.exr)")
    sp.set_defaults(func=cmd_reference)

    sp = sub.add_parser("import", help="convert a Mitsuba 3 XML or an OBJ (+MTL) scene into a scene file")
    sp.add_argument("file", type=Path, help="a .xml (Mitsuba 3) or .obj file")
    sp.add_argument("--out", type=Path, required=True, help="the scene file to write (.toml)")
    sp.add_argument("--approximate-materials", action="store_true",
                    help="approximate materials that are not diffuse as diffuse, each with a note, instead of "
                         "refusing them (OBJ: a black Kd with a specular Ks, a diffuse texture; Mitsuba XML: "
                         "conductors, plastics, principled BSDFs, bitmap textures; dielectrics stay refused)")
    sp.set_defaults(func=cmd_import)

    sp = sub.add_parser("export", help="write the scene as a Mitsuba XML file")
    sp.add_argument("scene")
    sp.add_argument("--mitsuba-xml", type=Path, required=True, metavar="PATH")
    sp.add_argument("--spp", type=int, default=256)
    sp.set_defaults(func=cmd_export)

    from radiosity.comparisons.harness import BREAKDOWN_RAYS, BREAKDOWNS, DEFAULT_BREAKDOWN
    from radiosity.display.reconstruct import display_names
    from radiosity.meshers import DEFAULT_MESHER, mesher_names
    from radiosity.options import DEFAULT_DISPLAY

    sp = sub.add_parser("solve", help="solve a scene with hierarchical radiosity and render it")
    sp.add_argument("scene")
    sp.add_argument("--mesher", default=DEFAULT_MESHER, choices=mesher_names(), metavar="NAME",
                    help=f"initial mesh ({', '.join(mesher_names())}; default {DEFAULT_MESHER})")
    sp.add_argument("--mesher-option", action="append", metavar="KEY=VALUE", help="an option of the mesher")
    _add_options(sp, _solver_schema())
    sp.add_argument("--display", choices=display_names(), default=DEFAULT_DISPLAY,
                    help="reconstruction: constant, gouraud, point (point collocation, exact direct light), "
                         "quadratic (point collocation, P2 elements; default)")
    sp.add_argument("--spp", type=int, default=16, help="samples per pixel of the display render (antialiasing)")
    sp.add_argument("--out", type=Path, default=None, help="output folder (default out/SCENE-MESHER)")
    _add_overwrite_flag(sp)
    sp.set_defaults(func=cmd_solve)

    sp = sub.add_parser("mesh", help="draw each surface's initial mesh and its shadows (SVG, PNG, index.html)")
    sp.add_argument("scene")
    sp.add_argument("--mesher", default=DEFAULT_MESHER, choices=mesher_names(), metavar="NAME",
                    help=f"initial mesh ({', '.join(mesher_names())}; default {DEFAULT_MESHER})")
    sp.add_argument("--mesher-option", action="append", metavar="KEY=VALUE", help="an option of the mesher")
    sp.add_argument("--surface", default=None, metavar="NAME",
                    help="draw only this surface (default: every surface with a penumbra or several elements)")
    sp.add_argument("--size", type=int, default=800, metavar="PX", help="larger side of the plot (default 800)")
    sp.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    _add_overwrite_flag(sp)
    sp.set_defaults(func=cmd_mesh)

    sp = sub.add_parser("compare", help="score meshing variants against the path-traced reference; write a report")
    sp.add_argument("scene", nargs="?", default=None, help="the scene (omitted with --suite)")
    sp.add_argument("--suite", action="store_true",
                    help="compare every scene of the scene suite (the suite-* built-ins and vega-room), each with "
                         "its report, and write a summary across them (default out/compare-suite)")
    sp.add_argument("--meshers", default=None, metavar="A,B,...",
                    help="variants (or meshers) to run, in order (default: every variant of the file)")
    sp.add_argument("--variants", type=Path, default=None, metavar="FILE",
                    help="variants file (default: the built-in comparisons/variants.toml)")
    sp.add_argument("--pt-spp", type=_positive_list(int), default=None, metavar="N,N,...",
                    help="path-tracing sample counts of the equal-time curve (default 1,4,16,64,256,1024; up to "
                         "4096 takes minutes more; '' to skip)")
    sp.add_argument("--sweep", type=_positive_list(float), default=None, metavar="F,F,...",
                    help="bf_eps factors of every variant's error curve (default: each variant's own, else 10,3; "
                         "'' for none)")
    sp.add_argument("--display", choices=display_names(), default=DEFAULT_DISPLAY,
                    help="reconstruction of every variant (default quadratic)")
    sp.add_argument("--breakdown", choices=BREAKDOWNS, default=DEFAULT_BREAKDOWN,
                    help="what the reconstruction and the visibility contribute, per variant: 'displays' (default) "
                         "shows the same solution in every display; 'full' also solves the same mesh with "
                         f"{BREAKDOWN_RAYS} rays per link; 'none' skips both")
    sp.add_argument("--reference", type=Path, default=None, metavar="EXR",
                    help="score against this EXR (same camera and resolution) instead of the committed reference; "
                         "its sidecar JSON's scene hash is checked when there is one")
    sp.add_argument("--no-denoise", action="store_true",
                    help="leave denoised path tracing (Intel Open Image Denoise) out of the equal-time race")
    sp.add_argument("--thresholds", type=Path, default=None, metavar="FILE",
                    help="hold the limits of FILE (the format of comparisons/thresholds.toml: scene, variant, "
                         "limits) and write thresholds.xml (JUnit) beside the report; exit status 3 when one breaks")
    sp.add_argument("--seeds", type=_seed_list, default=None, metavar="S,S,...",
                    help="the seeds every variant runs at (default 0,1,2): the first in full (error curves, "
                         "breakdown, images, intervals), the others at each variant's default point, for the spread "
                         "over seeds (--seed S: that seed alone)")
    _add_executor_flags(sp)
    _add_options(sp, _solver_schema({"seed", "variant"}))
    sp.add_argument("--out", type=Path, default=None, help="output folder (default out/compare-SCENE)")
    _add_overwrite_flag(sp)
    sp.set_defaults(func=cmd_compare)

    sp = sub.add_parser("sweep", help="run scenes x variants x solver settings x seeds (cached); write one table "
                                      "(Parquet) and a summary over seeds")
    sp.add_argument("spec", type=Path, help="the sweep's TOML spec (see comparisons/sweep.py)")
    sp.add_argument("--cache", type=Path, default=None, metavar="DIR",
                    help="where task results are kept between runs (default out/cache)")
    sp.add_argument("--variant", default=None, help="Mitsuba variant (default llvm_ad_rgb)")
    _add_executor_flags(sp)
    sp.add_argument("--out", type=Path, default=None, help="output folder (default out/sweep-NAME)")
    _add_overwrite_flag(sp)
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("diff", help="compare two EXR images (with the reference's variance layer, if it has one, "
                                     "also the bias-corrected MSE and relMSE)")
    sp.add_argument("reference", type=Path)
    sp.add_argument("test", type=Path)
    sp.add_argument("--metric", action="append", choices=DIFF_METRICS,
                    help="a metric to print (repeatable; default all)")
    sp.add_argument("--heatmap", type=Path, default=None, metavar="PATH", help="write the HDR-FLIP error map (PNG)")
    sp.add_argument("--json", action="store_true", help="print the metrics as JSON")
    sp.set_defaults(func=cmd_diff)

    sp = sub.add_parser("preview", help="show where a scene's committed reference preview is")
    sp.add_argument("scene")
    sp.set_defaults(func=cmd_preview)
    return p


_INTERRUPTED = []  # the signals received by this process's main()


def _memory_text():
    from radiosity.runtime.resources import available_memory

    have = available_memory()
    return "an unknown amount available" if have is None else f"{have / 2**30:.1f} GiB available now"


def _on_signal(signum, frame):
    _INTERRUPTED.append(signal.Signals(signum).name)
    deliver(signal.Signals(signum).name, frame)


def main(argv=None, _restore_signals=True):
    """Run one command; returns its exit status (0 done, 1 a variant failed, 2 a named error,
    130 interrupted by SIGINT or SIGTERM)."""
    import warnings

    previous = {}
    _INTERRUPTED.clear()
    shown = warnings.showwarning  # (no import here: the signal handlers must come early)

    def show(message, category, filename, lineno, file=None, line=None):
        if category.__name__ == "ImportNote":  # radiosity.scene.importer's notes, said plainly
            print(f"radiosity: note: {message}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    unraisable = sys.unraisablehook
    sys.unraisablehook = quiet_unraisable(unraisable)
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(ValueError):  # not the main thread
            previous[sig] = signal.signal(sig, _on_signal)
    try:
        try:
            from radiosity.comparisons.executor import ExecutorError
            from radiosity.comparisons.sweep import SweepError
            from radiosity.comparisons.variants import VariantError
            from radiosity.io.files import ImageError, OutputError
            from radiosity.options import OptionError
            from radiosity.references.render import ReferenceError
            from radiosity.runtime.backend import BackendError
            from radiosity.runtime.resources import SizeError
            from radiosity.scene.files import SceneError

            args = build_parser().parse_args(argv)
            errors = (SceneError, BackendError, VariantError, OptionError, ReferenceError, ImageError, OutputError,
                      SweepError, ExecutorError,
                      SizeError, FileNotFoundError)
            try:
                return args.func(args)
            except errors as e:
                if _INTERRUPTED:
                    raise  # a signal broke what failed (Mitsuba's start-up, say): an interruption
                print(f"radiosity: error: {e}", file=sys.stderr)
                return 2
            except MemoryError as e:  # numpy's "Unable to allocate ..." and the like
                if _INTERRUPTED:
                    raise
                detail = str(e) or "an allocation failed"
                print(f"radiosity: error: out of memory in {args.command}: {detail}; the machine has "
                      f"{_memory_text()} (lower the resolution, the samples or the mesh's size, or raise --bf-eps)",
                      file=sys.stderr)
                return 2
            except OSError as e:  # writing: a full disk, a folder removed meanwhile
                if _INTERRUPTED:
                    raise
                print(f"radiosity: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
                return 2
        except BaseException as e:
            # a signal inside an extension module (Mitsuba's import, say) can surface as another
            # exception (SystemError: "returned a result with an exception set")
            if not (isinstance(e, KeyboardInterrupt) or _INTERRUPTED):
                raise
            settle()
            why = e.args[0] if isinstance(e, Interrupted) and e.args else (_INTERRUPTED or ["SIGINT"])[-1]
            print(f"radiosity: interrupted ({why}); every output is complete or absent (each file and each "
                  "solve's folder is written whole or not at all)", file=sys.stderr)
            return 130
    finally:
        settle()
        sys.unraisablehook = unraisable
        warnings.showwarning = shown
        for sig, h in previous.items() if _restore_signals else ():
            with contextlib.suppress(ValueError, TypeError):
                signal.signal(sig, h)


def entry():
    """The console script: :func:`main`, then a hard exit. Every output is already complete or
    absent by then; Mitsuba's and Dr.Jit's teardown takes time (a signal during it would kill the
    process with no word) and, after an interruption, can abort it. A signal that arrives once
    the command has returned changes nothing but the status (130)."""
    try:
        code = main(_restore_signals=False)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    except Interrupted:
        code = 130
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
