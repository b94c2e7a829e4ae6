"""Variants: named meshers with their options, read from a strict TOML file.

The default set is ``comparisons/variants.toml``; its header documents the format. Mesher options
and solver settings are checked by the same schema as the command line's
(:mod:`radiosity.options`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from radiosity.io.files import package_path

DEFAULT_FILE = package_path("radiosity.comparisons", "variants.toml")


class VariantError(ValueError):
    """A variants file is invalid; the message names the file, the variant and the problem."""

    def __init__(self, path, obj, problem):
        where = f"{path}: {obj}: " if obj else f"{path}: "
        super().__init__(where + problem)


@dataclass
class Variant:
    name: str
    mesher: str
    options: dict = field(default_factory=dict)  #: mesher options
    solver: dict = field(default_factory=dict)  #: SolveOptions fields
    description: str = ""
    #: bf_eps factors of the variant's error curve (None: the comparison's default)
    sweep: tuple | None = None

    def label(self):
        opts = ", ".join(f"{k}={v}" for k, v in self.options.items())
        return f"{self.mesher}({opts})" if opts else self.mesher


_TOP = {"default", "variant"}
_KEYS = {"name", "mesher", "options", "solver", "description", "sweep"}
#: SolveOptions fields a variant may not set (the comparison sets them for all variants)
_RESERVED = {"seed", "variant"}


def _settings(path, where, item, key, options, label, unknown):
    """The table ``item[key]`` (default empty), each key one of ``options``
    (:class:`radiosity.options.Option`) with a valid value; ``unknown(k)`` words the error for
    a key it does not know."""
    from radiosity.options import OptionError

    table = item.get(key, {})
    if not isinstance(table, dict):
        raise VariantError(path, where, f"'{key}' must be a table")
    known = {o.name: o for o in options}
    out = {}
    for k, v in table.items():
        if k not in known:
            raise VariantError(path, where, unknown(k))
        try:
            out[k] = known[k].check(v)
        except OptionError as e:
            raise VariantError(path, where, f"{label} {k!r} {e.problem}") from None
    return out


def _solver_schema():
    from radiosity.options import options_of
    from radiosity.solver.options import SolveOptions

    return [o for o in options_of(SolveOptions) if o.name not in _RESERVED]


def _unknown_solver_setting(k):
    if k in _RESERVED:
        return f"solver setting {k!r} is the comparison's own (radiosity compare --{k}), not a variant's"
    allowed = sorted(o.name for o in _solver_schema())
    return f"unknown solver setting {k!r} (allowed: {', '.join(allowed)})"


def parse_variants(data, path="<variants>"):
    """Validate a parsed variants document, ``-> (list of Variant, default name)``."""
    from radiosity.meshers import MESHERS

    unknown = set(data) - _TOP
    if unknown:
        raise VariantError(path, None, f"unknown key(s) {', '.join(sorted(unknown))} (allowed: default, variant)")
    items = data.get("variant")
    if not isinstance(items, list) or not items:
        raise VariantError(path, None, "no [[variant]] tables")
    solver_schema = _solver_schema()
    out, seen = [], set()
    for n, item in enumerate(items):
        where = f"variant {n + 1}"
        if not isinstance(item, dict):
            raise VariantError(path, where, "is not a table")
        if "name" in item:
            where = f"variant {item['name']!r}"
        bad = set(item) - _KEYS
        if bad:
            raise VariantError(path, where, f"unknown key(s) {', '.join(sorted(bad))} "
                                            f"(allowed: {', '.join(sorted(_KEYS))})")
        for key in ("name", "mesher"):
            if not isinstance(item.get(key), str) or not item[key]:
                raise VariantError(path, where, f"needs a string {key!r}")
        name = item["name"]
        if name in seen:
            raise VariantError(path, where, "name used twice")
        if any(c in name for c in "/\\ ") or name.startswith("."):
            raise VariantError(path, where, "name must be usable as a folder name (no spaces or slashes)")
        seen.add(name)
        m = MESHERS.get(item["mesher"])
        if m is None:
            raise VariantError(path, where, f"unknown mesher {item['mesher']!r} "
                                            f"(available: {', '.join(sorted(MESHERS))})")
        options = _settings(path, where, item, "options", m.options, "option",
                            lambda k, m=m: f"mesher {m.name!r} has no option {k!r} "
                                      f"(it takes: {', '.join(m.option_names) or 'none'})")
        solver = _settings(path, where, item, "solver", solver_schema, "solver setting", _unknown_solver_setting)
        sweep = item.get("sweep")
        if sweep is not None:
            if not isinstance(sweep, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                      and math.isfinite(x) and x > 0 for x in sweep):
                raise VariantError(path, where, "'sweep' must be a list of positive bf_eps factors")
            sweep = tuple(float(x) for x in sweep)
        desc = item.get("description", "")
        if not isinstance(desc, str):
            raise VariantError(path, where, "'description' must be a string")
        out.append(Variant(name, item["mesher"], options, solver, desc, sweep))
    default = data.get("default", out[0].name)
    if default not in seen:
        raise VariantError(path, "default", f"names no variant: {default!r}")
    return out, default


def read_toml(path):
    """A TOML file's document; a missing file or bad TOML is a :class:`VariantError` naming the file."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise VariantError(path, None, "no such file") from None
    except tomllib.TOMLDecodeError as e:
        raise VariantError(path, None, f"not valid TOML: {e}") from None


def load_variants(path=None):
    """Read a variants file (default: ``comparisons/variants.toml``), ``-> (list of Variant, default name)``."""
    path = Path(path) if path else DEFAULT_FILE
    return parse_variants(read_toml(path), path)


def select(variants, names, path="<variants>"):
    """The variants named in ``names`` (in that order); a name that is a mesher gives its default variant."""
    from radiosity.meshers import MESHERS

    by_name = {v.name: v for v in variants}
    out = []
    if len(set(names)) != len(names):
        raise VariantError(path, "--meshers", f"names a variant twice: {', '.join(names)}")
    for n in names:
        if n in by_name:
            out.append(by_name[n])
        elif n in MESHERS:
            out.append(Variant(n, n))
        else:
            raise VariantError(path, f"--meshers {n!r}", "is neither a variant nor a mesher "
                                                          f"(variants: {', '.join(by_name)})")
    return out
