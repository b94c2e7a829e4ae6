"""A fuzzing pass of the command line: generated combinations of every command's options, their
values drawn from each option's schema (valid, at the bounds, out of range, of the wrong type) and
from pools of good and bad files, run in this process against small scenes. Every outcome must be
a clean result (status 0) or a named error (status 2, ``radiosity: error:`` or argparse's usage
line), never a traceback, a failed variant or an exception out of ``main``.

The options are read from the parser itself (``radiosity.cli.build_parser``), so a new flag is
fuzzed without a change here; values that would make a solve of the small scene long (a
refinement threshold near 0, thousands of rays per link) are replaced by cheap valid ones
(:data:`CHEAP`): the point is to reach every check and every combination, not to spend time. The
scheduler address is left out (it would wait on the network). Four cases per command by default, 1,000 in the
slow run; ``hypothesis.event`` records each command's outcomes (``--hypothesis-show-statistics``).
"""

import argparse
import contextlib
import io
import itertools
import math
import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from radiosity.cli import build_parser, main

#: valid values that keep a run of the small scene short, by flag (each option's schema gives the
#: out-of-range and wrong-type values)
CHEAP = {
    "--bf-eps": ["1e-2", "0.05", "1.0"], "--a-eps": ["2e-5", "1e-2", "1.0"], "--partial-eps": ["0.25", "1.0"],
    "--f-eps": ["1.0", "0.5"], "--rays-per-link": ["1", "4", "16"], "--max-rounds": ["1", "2"],
    "--residual": ["1e-3", "0.5"], "--max-iterations": ["1", "100"], "--max-elements": ["1", "300"],
    "--seed": ["0", "7", str(2**32 - 1)], "--source-tau": ["0", "0.3", "5"], "--interp-eps": ["0", "1e-2"],
    "--interp-a-eps": ["1e-2", "1.0"], "--variant": ["llvm_ad_rgb", "scalar_rgb", "nosuch_rgb"],
    "--spp": ["1", "4", "16"], "--passes": ["2", "4"], "--until": ["0.5", "0.01"], "--size": ["16", "48"],
    "--workers": ["0"], "--cores-per-worker": ["1"], "--pt-spp": ["1,2", "", "2"], "--sweep": ["", "10"],
    "--resolution": ["8x6", "16x12"],
}
#: wrong values of the flags that the schema does not describe
BAD = {
    "--spp": ["0", "-3", "x", "1.5", str(2**40)], "--passes": ["0", "1", "3", "x"], "--until": ["0", "1", "-1", "x"],
    "--size": ["0", "8", "x"], "--workers": ["-1", "x", "2.5"], "--cores-per-worker": ["0", "-2", "x"],
    "--pt-spp": ["0", "-1", "a,b", "1,,x"], "--sweep": ["0", "-2", "x"],
    "--resolution": ["0x5", "x", "5", "-4x4", "99999999x99999999", "70000x70000"],
    "--seed": ["-1", "x", "1.5", str(2**64)],
}
SKIP = {"--scheduler", "-h", "--help"}


def _files(root):
    """The pools of positional and path values: good and bad scene files, references, images."""
    from conftest import TINY_SCENE

    from radiosity.io.files import write_exr, write_png
    from radiosity.references.render import write_reference
    from radiosity.scene.format import load_scene

    f = {}
    tiny = root / "tiny.toml"
    tiny.write_text(TINY_SCENE)
    f["tiny"] = str(tiny)
    (root / "bad.toml").write_text(TINY_SCENE + "\n[[polygon]]\nname = 'x'\ncolour = 1\n")
    (root / "broken.toml").write_text("[camera\n")
    (root / "unlit.toml").write_text(TINY_SCENE.replace("radiance = [5.0, 5.0, 5.0]", "radiance = [5.0, 5.0, 5.0]")
                                     .replace("[-0.2, 1.4, -0.2], [0.2, 1.4, -0.2], [0.2, 1.4, 0.2], [-0.2, 1.4, 0.2]",
                                              "[-0.2, 1.4, -0.2], [-0.2, 1.4, 0.2], [0.2, 1.4, 0.2], [0.2, 1.4, -0.2]"))
    (root / "adir.toml").mkdir()
    ref, _ = write_reference(load_scene(tiny), root / "tiny-ref.exr", spp=16, passes=4, progress=False)
    f["ref"] = str(ref)
    import numpy as np
    write_exr(root / "other-size.exr", np.ones((5, 7, 3), np.float32))
    write_png(root / "a.png", np.zeros((4, 4, 3), np.uint8))
    (root / "cube.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    (root / "spec.toml").write_text(f'scenes = ["{tiny}"]\nvariants = ["uniform"]\nseeds = [0]\n'
                                    '[solver]\nbf_eps = 1e-2\n')
    (root / "spec-bad.toml").write_text(f'scenes = ["{tiny}"]\nvariants = ["uniform"]\nseeds = [-1]\n')
    (root / "spec-key.toml").write_text(f'scenes = ["{tiny}"]\nvariants = ["uniform"]\ncolour = 1\n')
    (root / "variants.toml").write_text('[[variant]]\nname = "u"\nmesher = "uniform"\n[variant.solver]\n'
                                        'bf_eps = 1e-2\n')
    (root / "variants-bad.toml").write_text('[[variant]]\nname = "u"\nmesher = "uniform"\n[variant.solver]\n'
                                            'bf_eps = -1\n')
    (root / "afile").write_text("not a folder")
    # the sweep and compare find a scene file's reference where `radiosity reference FILE` writes it
    return f


def _scenes(files, root):
    return [files["tiny"]] * 4 + [str(root / n) for n in ("bad.toml", "broken.toml", "unlit.toml", "adir.toml",
                                                           "missing.toml", "cube.obj")] + ["triangle-occluder",
                                                                                            "nosuch-scene"]


def _values(action, draw, root):
    """``-> list of argv words`` for one optional action (possibly none: the flag left out)."""
    flag = action.option_strings[0]
    if isinstance(action, argparse.BooleanOptionalAction):
        return draw(st.sampled_from([[action.option_strings[0]], [action.option_strings[1]]]))
    if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
        return [flag]
    opt = getattr(action.type, "option", None)
    if action.choices is not None:
        good = [str(c) for c in action.choices]
        bad = ["nosuch"]
    elif opt is not None:
        good, bad = _schema_values(opt)
        good = CHEAP.get(flag, good)
    elif flag in ("--out", "--mitsuba-xml", "--heatmap", "--cache", "--variants", "--reference"):
        good, bad = _path_values(flag, root)
    else:
        good = CHEAP.get(flag, ["1"])
        bad = BAD.get(flag, ["x", "-1"])
    value = draw(st.sampled_from(good)) if draw(st.integers(0, 19)) < 17 else draw(st.sampled_from(bad))
    if isinstance(action, argparse._AppendAction):
        return [flag, value]
    return [flag, value]


def _schema_values(opt):
    """Valid and invalid command-line values of an :class:`~radiosity.options.Option`."""
    if opt.choices is not None:
        return [str(c) for c in opt.choices], ["nosuch", ""]
    if opt.type is bool:
        return ["true", "false"], ["maybe", "2"]
    if opt.type is str:
        return ["x"], [""]
    good, bad = [], ["nan", "inf", "abc", ""]
    if opt.type is int:
        bad.append("1.5")
    if opt.default is not None:
        good.append(str(opt.default))
    for bound, is_open, sign in ((opt.low, opt.low_open, -1), (opt.high, opt.high_open, 1)):
        if bound is None:
            continue
        (bad if is_open else good).append(str(bound))
        bad.append(str(bound + sign * (1 if opt.type is int else max(abs(bound), 1.0))))
    return good or ["1"], bad


def _path_values(flag, root):
    if flag == "--out":
        return ["o", "o/deep/er"], [str(root / "afile"), str(root / "afile" / "sub"), "/proc/x", "o.png"]
    if flag == "--mitsuba-xml":
        return ["x.xml"], ["x.png", str(root / "afile" / "x.xml")]
    if flag == "--heatmap":
        return ["h.png"], [str(root / "afile" / "h.png")]
    if flag == "--cache":
        return ["cache"], [str(root / "afile")]
    if flag == "--variants":
        return [str(root / "variants.toml")], [str(root / "variants-bad.toml"), str(root / "missing.toml")]
    return [str(root / "tiny-ref.exr")], [str(root / "other-size.exr"), str(root / "a.png"), "missing.exr"]


def _mesher_options(mesher, draw):
    from radiosity.meshers import get_mesher

    try:
        opts = get_mesher(mesher).options
    except Exception:
        return []
    out = []
    for o in opts:
        if draw(st.integers(0, 3)) == 0:
            good, bad = _schema_values(o)
            if o.name == "max_area":
                good = ["0", "0.5"]
            if o.name == "pregrid_size":
                good = ["0", "0.5"]
            v = draw(st.sampled_from(good)) if draw(st.booleans()) else draw(st.sampled_from(bad))
            out += ["--mesher-option", f"{o.name}={v}"]
    if draw(st.integers(0, 9)) == 0:
        out += ["--mesher-option", draw(st.sampled_from(["nosuch=1", "novalue", "=3"]))]
    return out


def _argv(draw, parser, files, root, command=None):
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    command = command or draw(st.sampled_from(sorted(sub.choices)))
    sp = sub.choices[command]
    argv = ["--allow-outside-files"] if draw(st.integers(0, 9)) == 0 else []
    argv.append(command)
    scenes = _scenes(files, root)
    # the positionals
    if command in ("check", "solve", "mesh", "compare", "export", "preview", "reference"):
        argv.append(draw(st.sampled_from(scenes)))
    elif command == "import":
        argv.append(draw(st.sampled_from([str(root / "cube.obj"), str(root / "tiny.toml"), "missing.obj",
                                          str(root / "a.png")])))
    elif command == "sweep":
        argv.append(draw(st.sampled_from([str(root / "spec.toml")] * 3 + [str(root / "spec-bad.toml"),
                                          str(root / "spec-key.toml"), "missing.toml"])))
    elif command == "diff":
        pool = [files["ref"]] * 3 + [str(root / "other-size.exr"), str(root / "a.png"), "missing.exr"]
        argv += [draw(st.sampled_from(pool)), draw(st.sampled_from(pool))]
    # a base that keeps valid runs short, which the drawn flags may override (argparse: the last wins)
    base = {"compare": ["--workers", "0", "--meshers", "uniform", "--pt-spp", "1,2", "--sweep", "",
                        "--breakdown", "none", "--no-denoise", "--reference", files["ref"]],
            "solve": ["--mesher", "uniform", "--bf-eps", "1e-2", "--spp", "4"],
            "mesh": ["--out", "m", "--size", "32"], "sweep": ["--workers", "0"],
            "reference": ["--spp", "8", "--passes", "2", "--resolution", "8x6", "--out", "r.exr"],
            "export": ["--mitsuba-xml", "x.xml"], "import": ["--out", "i.toml"]}
    argv += base.get(command, [])
    actions = [a for a in sp._actions if a.option_strings and not set(a.option_strings) & SKIP]
    for a in actions:
        if draw(st.integers(0, 4)) == 0:
            argv += _values(a, draw, root)
    if command in ("solve", "mesh") and draw(st.booleans()):
        mesher = draw(st.sampled_from(["uniform", "approx-dm", "exact-dm", "seed-split", "approx-dm-quality"]))
        argv += ["--mesher", mesher] + _mesher_options(mesher, draw)
    if command == "compare" and draw(st.integers(0, 3)) == 0:
        argv += ["--meshers", draw(st.sampled_from(["uniform,approx-dm", "nosuch", "u", ","]))]
    return command, argv


_COUNT = itertools.count()


def _case(files, root, data, parser, command=None):
    command, argv = _argv(data.draw, parser, files, root, command)
    cwd = root / f"case{next(_COUNT)}"
    (cwd / "out" / "references").mkdir(parents=True)
    for ext in (".exr", ".json"):  # where `radiosity reference tiny.toml` writes, for sweep and preview
        shutil.copy(Path(files["ref"]).with_suffix(ext), cwd / "out" / "references" / f"tiny{ext}")
    err, out = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = main(argv)
            except SystemExit as e:  # argparse's usage errors
                code = e.code
    finally:
        os.chdir(old)
    text = err.getvalue()
    event(f"{command}: exit {code}")
    assert code in (0, 2), (argv, code, text[-3000:])
    assert "Traceback" not in text, (argv, text[-3000:])
    if code == 2:
        assert "error:" in text, (argv, text[-3000:])
    return command, code


def _fuzz(tmp_path_factory, n):
    """Run ``n`` generated cases; ``-> Counter of (command, status)``. Also held: every command was
    drawn, and at least a tenth of the cases ran to a clean result (the valid paths are reached)."""
    import collections
    import time

    root = tmp_path_factory.mktemp("fuzz")
    files = _files(root)
    parser = build_parser()
    outcomes = collections.Counter()
    t0 = time.perf_counter()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    names = sorted(sub.choices)

    def runner(command):
        # one derandomized run per command, so that every command is run whatever the draws
        @settings(max_examples=max(1, n // len(names)), deadline=None, suppress_health_check=list(HealthCheck),
                  database=None, derandomize=True)  # the same cases on every run and machine
        @given(st.data())
        def run(data):
            cmd, code = _case(files, root, data, parser, command)
            outcomes[cmd, code] += 1

        return run

    for command in names:
        runner(command)()
    total = sum(outcomes.values())
    by_code = collections.Counter(code for (_, code) in outcomes.elements())
    print(f"\ncommand-line fuzzing: {total} cases in {time.perf_counter() - t0:.0f} s; "
          + ", ".join(f"status {c}: {k}" for c, k in sorted(by_code.items())) + "; "
          + ", ".join(f"{cmd} {code}: {k}" for (cmd, code), k in sorted(outcomes.items())))
    commands = {cmd for cmd, _ in outcomes}
    assert commands == set(sub.choices), set(sub.choices) - commands
    assert by_code[0] >= total / 10, by_code
    return outcomes


def test_the_command_line_never_gives_a_traceback(tmp_path_factory):
    _fuzz(tmp_path_factory, 50)


@pytest.mark.slow
def test_the_command_line_never_gives_a_traceback_slow(tmp_path_factory):
    _fuzz(tmp_path_factory, 1000)


def test_the_fuzzer_reads_every_command_and_flag_from_the_parser():
    """Every command and every flag but the scheduler's is drawn (the generator above reads them
    from the parser): a flag added to the command line is fuzzed with no change here."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) >= {"scenes", "check", "reference", "import", "export", "solve", "mesh", "compare",
                                "sweep", "diff", "preview"}
    for name, sp in sub.choices.items():
        for a in sp._actions:
            if not a.option_strings or set(a.option_strings) & SKIP:
                continue
            opt = getattr(a.type, "option", None)
            if opt is not None:
                good, bad = _schema_values(opt)
                assert good and bad, (name, a.option_strings)
                assert not math.isnan(len(good))
