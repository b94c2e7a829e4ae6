"""One option schema for the command line, the variants file and the Python API.

An :class:`Option` has a name, a type (taken from its default), a range or a set of
choices, and a meaning. Solver settings are the fields of
:class:`radiosity.solver.options.SolveOptions`, each declared with :func:`option_field`; mesher
options are declared as :class:`Option` objects when a mesher is registered
(:func:`radiosity.meshers.register`). The command line builds its flags from the schema,
the variants file and ``build_mesh`` check values with it, so a value is judged the same
way wherever it comes from, and before any work starts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

#: the display (:func:`radiosity.display.reconstruct.display_names`) of every entry point when none is
#: named: ``radiosity solve`` and ``compare``, :func:`radiosity.pipeline.run`, the comparisons,
#: sweeps and :func:`radiosity.display.reconstruct.reconstruct` itself
DEFAULT_DISPLAY = "quadratic"


class OptionError(ValueError):
    """An option's value is invalid; the message says where it came from, the option and the problem."""

    def __init__(self, where, name, problem):
        self.where, self.name, self.problem = where, name, problem
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}option {name!r} {problem}")


_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


@dataclass(frozen=True)
class Option:
    """One setting: its name, default, meaning and the values it takes.

    ``type`` is ``bool``, ``int``, ``float`` or ``str`` (default: the type of ``default``).
    Numbers must be finite and lie within ``[low, high]`` (``low_open``/``high_open`` make a
    bound strict); strings must be one of ``choices`` when it is given; ``nullable`` allows
    ``None`` (the default then comes from elsewhere, as the Mitsuba variant does).
    """

    name: str
    default: object
    help: str
    type: type = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    nullable: bool = False

    def __post_init__(self):
        if self.type is None:
            if self.default is None:
                raise TypeError(f"option {self.name!r}: give its type when its default is None")
            object.__setattr__(self, "type", type(self.default))
        if self.type not in (bool, int, float, str):
            raise TypeError(f"option {self.name!r}: unsupported type {self.type.__name__}")

    @property
    def flag(self):
        """The command-line flag, ``--bf-eps`` for ``bf_eps``."""
        return "--" + self.name.replace("_", "-")

    def describe(self):
        """The values the option takes, in words (``a number in (0, 1]``)."""
        if self.type is bool:
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.type is str:
            return "a string"
        kind = "an integer" if self.type is int else "a number"

        def num(x):
            return f"{x:d}" if isinstance(x, int) else f"{x:g}"

        if self.low is None and self.high is None:
            return f"{kind}" if self.type is int else "a finite number"
        if self.high is None:
            return f"{kind} {'>' if self.low_open else '>='} {num(self.low)}"
        if self.low is None:
            return f"{kind} {'<' if self.high_open else '<='} {num(self.high)}"
        lo, hi = "(" if self.low_open else "[", ")" if self.high_open else "]"
        return f"{kind} in {lo}{num(self.low)}, {num(self.high)}{hi}"

    def check(self, value, where=""):
        """``value`` if it is valid (ints widened to float where a float is expected), else
        :class:`OptionError`."""
        if value is None:
            if self.nullable:
                return None
            raise OptionError(where, self.name, f"must be {self.describe()}, got None")
        t = self.type
        if t is bool:
            if not isinstance(value, bool):
                raise OptionError(where, self.name, f"must be true or false, got {value!r}")
            return value
        if t is str:
            if not isinstance(value, str):
                raise OptionError(where, self.name, f"must be a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise OptionError(where, self.name, f"must be {self.describe()}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (t is int and not isinstance(value, int)):
            raise OptionError(where, self.name, f"must be {self.describe()}, got {value!r}")
        if t is float:
            value = float(value)
            if not math.isfinite(value):
                raise OptionError(where, self.name, f"must be {self.describe()}, got {value!r}")
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)) or \
                self.high is not None and (value > self.high or (self.high_open and value == self.high)):
            raise OptionError(where, self.name, f"must be {self.describe()}, got {value!r}")
        return value

    def parse(self, text, where=""):
        """The value of a command-line string (``true``/``false`` for booleans), checked."""
        s = str(text).strip()
        if self.type is bool:
            if s.lower() in _TRUE:
                return True
            if s.lower() in _FALSE:
                return False
            raise OptionError(where, self.name, f"must be true or false, got {text!r}")
        if self.type is str:
            return self.check(s, where)
        try:
            value = int(s) if self.type is int else float(s)
        except ValueError:
            raise OptionError(where, self.name, f"must be {self.describe()}, got {text!r}") from None
        return self.check(value, where)


def option_field(default, help, **spec):
    """A dataclass field declared as an :class:`Option` (see :func:`options_of`)."""
    return dataclasses.field(default=default, metadata={"option": dict(help=help, **spec)})


def options_of(cls):
    """The :class:`Option` of every field of a dataclass declared with :func:`option_field`."""
    out = []
    for f in dataclasses.fields(cls):
        spec = f.metadata.get("option")
        if spec is not None:
            out.append(Option(f.name, f.default, **spec))
    return out


def check_fields(obj, where=""):
    """Check (and normalise) every :func:`option_field` of a dataclass instance in place."""
    for opt in options_of(type(obj)):
        object.__setattr__(obj, opt.name, opt.check(getattr(obj, opt.name), where))


def check_all(options, values, where, *, kind="option"):
    """Check a mapping of values against a list of :class:`Option`, ``-> dict`` with every
    option (defaults filled in); an unknown name is an :class:`OptionError` listing the known."""
    known = {o.name: o for o in options}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise OptionError(where, unknown[0], f"is not a known {kind} (known: {', '.join(sorted(known)) or 'none'})")
    return {name: o.check(values[name], where) if name in values else o.default for name, o in known.items()}
