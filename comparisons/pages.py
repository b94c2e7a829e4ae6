"""The HTML pages of a comparison, a sweep and the scene suite, from jinja2 templates.

The templates live in ``comparisons/templates/``; every value is escaped by the template engine
(autoescaping), so a scene or variant name cannot inject markup. A page needs no server and no
network: styles and scripts are inline, every image is a file beside the page.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

TEMPLATES = Path(__file__).parent / "templates"


@functools.lru_cache(maxsize=1)
def environment():
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)),
                             autoescape=jinja2.select_autoescape(("html", "j2")), undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters["tojson_pretty"] = lambda o: json.dumps(o, indent=1, default=str)
    return env


def render(template, **context):
    """The page ``template`` (a file name in ``comparisons/templates/``) filled with ``context``."""
    return environment().get_template(template).render(**context)


def column(header, definition="", *, name=None, unit="", arrow=""):
    """A table column for the templates: its header, tooltip, unit and direction arrow."""
    return {"name": name, "header": header, "definition": definition, "unit": unit, "arrow": arrow}


def metric_column(name, header=None):
    """The column of registry metric ``name`` (:data:`comparisons.registry.METRICS`)."""
    from .registry import METRICS

    m = METRICS[name]
    return column(header or m.header, m.definition, name=name, unit=m.unit, arrow=m.arrow())
