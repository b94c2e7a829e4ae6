"""CI accuracy thresholds: limits on a variant's metrics, kept in ``comparisons/thresholds.toml``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from radiosity.io.files import package_path

from . import registry
from .variants import VariantError, read_toml

DEFAULT_FILE = package_path("radiosity.comparisons", "thresholds.toml")

#: a threshold's metric: any name of the metric registry (:data:`comparisons.registry.METRICS`)
METRICS = registry.METRICS


@dataclass
class Limit:
    metric: str
    min: float | None
    max: float | None
    measured: float


def load_thresholds(path=None):
    """Read the thresholds file, ``-> (scene name, variant name or None, list of Limit)``."""
    path = Path(path) if path else DEFAULT_FILE
    data = read_toml(path)
    bad = set(data) - {"scene", "variant", "limits"}
    if bad:
        raise VariantError(path, None, f"unknown key(s) {', '.join(sorted(bad))} (allowed: scene, variant, limits)")
    if not isinstance(data.get("scene"), str):
        raise VariantError(path, None, "needs a string 'scene'")
    if data.get("variant") is not None and not isinstance(data["variant"], str):
        raise VariantError(path, None, "'variant' must be a string")
    if not isinstance(data.get("limits", {}), dict):
        raise VariantError(path, "limits", "must be a table")
    limits = []
    for name, spec in data.get("limits", {}).items():
        if name not in METRICS:
            raise VariantError(path, f"limits.{name}", f"unknown metric (known: {', '.join(sorted(METRICS))})")
        if not isinstance(spec, dict) or set(spec) - {"min", "max", "measured"} or "measured" not in spec or \
                not ({"min", "max"} & set(spec)):
            raise VariantError(path, f"limits.{name}", "must be a table with 'measured' and 'min' and/or 'max'")
        for k, v in spec.items():
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise VariantError(path, f"limits.{name}", f"'{k}' must be a number, got {v!r}")
        lim = Limit(name, spec.get("min"), spec.get("max"), spec["measured"])
        if (lim.min is not None and lim.measured < lim.min) or (lim.max is not None and lim.measured > lim.max):
            raise VariantError(path, f"limits.{name}", f"its measured value {lim.measured} breaks its own limit")
        limits.append(lim)
    return data["scene"], data.get("variant"), limits


def check(record, limits):
    """Messages for every limit that ``record`` breaks (empty when all hold)."""
    out = []
    for lim in limits:
        v, _ = registry.value(record, lim.metric)
        where = f"{record['name']}: {lim.metric}"
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            out.append(f"{where} has no value (got {v!r})")
            continue
        if lim.max is not None and v > lim.max:
            out.append(f"{where} = {v:.6g} is above its limit {lim.max:.6g} (calibrated from {lim.measured:.6g})")
        if lim.min is not None and v < lim.min:
            out.append(f"{where} = {v:.6g} is below its limit {lim.min:.6g} (calibrated from {lim.measured:.6g})")
    return out


def evaluate(record, limits, *, missing=None):
    """Each limit against ``record``: ``[{"metric", "value", "min", "max", "measured", "passed",
    "message"}]`` (``message``: :func:`check`'s, or None when it holds). ``missing``: why there
    is no record (every limit then fails with that message)."""
    out = []
    for lim in limits:
        if missing is not None:
            out.append({"metric": lim.metric, "value": None, "min": lim.min, "max": lim.max,
                        "measured": lim.measured, "passed": False, "message": missing})
            continue
        msgs = check(record, [lim])
        v, _ = registry.value(record, lim.metric)
        out.append({"metric": lim.metric, "value": v if isinstance(v, (int, float)) else None, "min": lim.min,
                    "max": lim.max, "measured": lim.measured, "passed": not msgs,
                    "message": "; ".join(msgs) or None})
    return out


def junit_xml(scene, variant, results, source=None):
    """A JUnit XML report of :func:`evaluate`'s ``results``, one test case per limit, as CI
    systems display them (GitHub, GitLab, Jenkins)."""
    import xml.etree.ElementTree as ET

    failures = sum(not r["passed"] for r in results)
    suite = ET.Element("testsuite", name=f"radiosity thresholds: {scene} {variant}", tests=str(len(results)),
                       failures=str(failures), errors="0")
    if source:
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="thresholds_file", value=str(source))
    for r in results:
        case = ET.SubElement(suite, "testcase", classname=f"radiosity.{scene}.{variant}", name=r["metric"])
        if not r["passed"]:
            f = ET.SubElement(case, "failure", message=r["message"] or "", type="threshold")
            f.text = r["message"]
        else:
            out = ET.SubElement(case, "system-out")
            out.text = f"{r['metric']} = {r['value']!r} within [{r['min']}, {r['max']}]"
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suite, encoding="unicode") + "\n"
