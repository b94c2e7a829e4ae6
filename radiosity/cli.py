"""The ``radiosity`` command: a thin layer of subcommands over library calls."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _resolution(text):
    try:
        w, h = (int(x) for x in text.lower().split("x"))
        if w <= 0 or h <= 0:
            raise ValueError
        return (w, h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from None


def cmd_scenes(args):
    from .scene import builtin_scenes, load_scene

    for name in builtin_scenes():
        s = load_scene(name)
        print(f"{name:28s} {len(s.surfaces):3d} polygons  {len(s.emitters)} emitter(s)  hash {s.digest}  "
              f"{s.description[:60]}")
    return 0


def cmd_check(args):
    from .scene import load_scene

    s = load_scene(args.scene)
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
    from references.render import DEFAULT_PASSES, write_reference

    from .scene import load_scene

    s = load_scene(args.scene)
    path, meta = write_reference(s, args.out, spp=args.spp, passes=args.passes or DEFAULT_PASSES, seed=args.seed,
                                 resolution=args.resolution, variant=args.variant)
    e = meta["rel_stderr"]
    print(f"wrote {path} (+ .json, .png): {meta['resolution'][0]}x{meta['resolution'][1]}, {meta['spp']} spp, "
          f"{meta['render_time_s']} s; relative standard error: image mean {e['image_mean']:.2e}, "
          f"lit-region mean {e['lit_mean']:.2e}, lit pixel median {e['lit_pixel_median']:.2e}")
    return 0


def cmd_export(args):
    from .mitsuba_scene import export_xml
    from .scene import load_scene

    s = load_scene(args.scene)
    p = export_xml(s, args.mitsuba_xml, spp=args.spp)
    print(f"wrote {p} and its meshes in {p.parent / (p.stem + '_meshes')}")
    return 0


def cmd_preview(args):
    """Print where the committed reference preview of a scene is, checking it is current."""
    from references.render import load_reference

    from .scene import load_scene

    s = load_scene(args.scene)
    ref = load_reference(s)
    e = ref.meta["rel_stderr"]
    print(f"{s.name}: reference {ref.path} (preview {ref.path.with_suffix('.png')}), "
          f"{ref.meta['spp']} spp, relative standard error of the lit-region mean {e['lit_mean']:.1e}")
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="radiosity", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    sp = sub.add_parser("scenes", help="list the built-in scenes")
    sp.set_defaults(func=cmd_scenes)

    sp = sub.add_parser("check", help="validate a scene and print a summary")
    sp.add_argument("scene", help="built-in scene name or path to a .toml file")
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.set_defaults(func=cmd_check)

    sp = sub.add_parser("reference", help="path-trace a reference image with Mitsuba 3")
    sp.add_argument("scene")
    sp.add_argument("--spp", type=int, default=2048, help="samples per pixel (default 2048)")
    sp.add_argument("--passes", type=int, default=None, help="independent passes for the variance (default 16)")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--resolution", type=_resolution, default=None, help="WIDTHxHEIGHT (default: the scene camera's)")
    sp.add_argument("--variant", default=None, help="Mitsuba variant (default llvm_ad_rgb)")
    sp.add_argument("--out", type=Path, default=None, help="output EXR (default references/store/SCENE.exr)")
    sp.set_defaults(func=cmd_reference)

    sp = sub.add_parser("export", help="write the scene as a Mitsuba XML file")
    sp.add_argument("scene")
    sp.add_argument("--mitsuba-xml", type=Path, required=True, metavar="PATH")
    sp.add_argument("--spp", type=int, default=256)
    sp.set_defaults(func=cmd_export)

    sp = sub.add_parser("preview", help="show where a scene's committed reference preview is")
    sp.add_argument("scene")
    sp.set_defaults(func=cmd_preview)
    return p


def main(argv=None):
    from .backend import BackendError
    from .scene import SceneError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, BackendError) as e:
        print(f"radiosity: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("radiosity: interrupted; no partial output was written", file=sys.stderr)
        return 130
    except Exception as e:  # errors with a clear message from the library
        from references.render import ReferenceError

        if isinstance(e, ReferenceError):
            print(f"radiosity: error: {e}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
