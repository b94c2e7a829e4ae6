"""The option schema (radiosity.options): one judge of every setting, wherever it comes from."""

import math

import pytest

from radiosity.cli import build_parser
from radiosity.meshers import MESHERS, build_mesh
from radiosity.options import Option, OptionError, check_all, options_of
from radiosity.solver.options import SolveOptions


def test_numbers_are_finite_and_in_range():
    o = Option("x", 0.5, "a fraction", low=0.0, low_open=True, high=1.0)
    assert o.check(1) == 1.0 and isinstance(o.check(1), float)
    for bad in (0.0, -1e-9, 1.0000001, math.nan, math.inf, True, "0.5", None):
        with pytest.raises(OptionError, match=r"option 'x' must be a number in \(0, 1\]"):
            o.check(bad, "here")
    assert o.parse(" 0.25 ") == 0.25
    with pytest.raises(OptionError, match="got 'abc'"):
        o.parse("abc")


def test_integers_booleans_and_choices_are_strict():
    n = Option("n", 16, "rays", low=1)
    assert n.check(3) == 3 and n.parse("3") == 3
    for bad in (1.5, True, 0, "3"):
        with pytest.raises(OptionError, match="must be an integer >= 1"):
            n.check(bad)
    with pytest.raises(OptionError, match="must be an integer"):
        n.parse("1.5")
    b = Option("flag", False, "a switch")
    assert b.parse("yes") is True and b.parse("0") is False
    with pytest.raises(OptionError, match="must be true or false, got 'maybe'"):
        b.parse("maybe")
    with pytest.raises(OptionError, match="must be true or false"):
        b.check(1)
    c = Option("way", "tree", "hierarchy", choices=("flat", "tree"))
    with pytest.raises(OptionError, match="must be one of 'flat', 'tree', got 'sideways'"):
        c.check("sideways")


def test_check_all_fills_defaults_and_names_unknown_options():
    opts = [Option("a", 1, "one"), Option("b", "x", "two")]
    assert check_all(opts, {"a": 2}, "w") == {"a": 2, "b": "x"}
    with pytest.raises(OptionError, match=r"w: option 'c' is not a known option \(known: a, b\)"):
        check_all(opts, {"c": 1}, "w")


def test_solve_options_are_checked_when_made():
    SolveOptions(bf_eps=1e30, f_eps=0.05)  # bf_eps >= 1 turns the transport test off for visible links
    for kw, words in [({"bf_eps": 0}, "'bf_eps' must be a number > 0"),
                      ({"rays_per_link": 0}, "'rays_per_link' must be an integer in [1, 4096]"),
                      ({"seed": -1}, "'seed' must be an integer in [0,"),
                      ({"seed": 1.5}, "'seed' must be an integer"),
                      ({"leaf_gather": "yes"}, "'leaf_gather' must be true or false"),
                      ({"residual": 1.0}, "'residual' must be a number in (0, 1)")]:
        with pytest.raises(OptionError) as e:
            SolveOptions(**kw)
        assert words in str(e.value) and str(e.value).startswith("solver settings:")


def test_every_solver_setting_has_one_command_line_flag():
    """The solve command's flags are the schema's: one per SolveOptions field, with its meaning."""
    parser = build_parser()
    solve = parser._subparsers._group_actions[0].choices["solve"]
    flags = {s for a in solve._actions for s in a.option_strings}
    for o in options_of(SolveOptions):
        assert o.flag in flags, o.name
        if o.type is bool:
            assert "--no-" + o.flag[2:] in flags
    assert {o.name for o in options_of(SolveOptions)} == set(SolveOptions.__dataclass_fields__)


def test_every_mesher_option_is_declared_and_checked(scene):
    """build_mesh checks each option against the mesher's schema before any work."""
    s = scene("triangle-occluder")
    for m in MESHERS.values():
        for o in m.options:
            assert isinstance(o, Option) and o.help
            o.check(o.default)  # every default is valid
    with pytest.raises(OptionError, match="mesher 'seed-split': option 'hierarchy' must be one of"):
        build_mesh(s, "seed-split", hierarchy="sideways")
    with pytest.raises(OptionError, match="option 'grid' is not a known option of mesher 'uniform'"):
        build_mesh(s, "uniform", grid=2)
    with pytest.raises(KeyError, match="unknown mesher 'nope'"):
        build_mesh(s, "nope")
