"""A comparison's report as a reader's browser shows it: the figures of
:func:`comparisons.browser.inspect_page` and a screenshot of the first 1280 x 800 screen.

    .venv/bin/python benchmarks/report_page.py out/compare-vega-room --screenshot docs/report.png

Prints where the verdict and the key table end on the first screen, the page's width at 800 px,
the images that did not load, the inspector's A/B flip and the console errors; exits with 1 when a
check fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from radiosity.comparisons.browser import inspect_page


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="a comparison's output folder (holding report.html)")
    ap.add_argument("--screenshot", help="write the first 1280 x 800 screen here (PNG)")
    a = ap.parse_args(argv)
    got = inspect_page(Path(a.folder) / "report.html", screenshot=a.screenshot)
    fs = got["first_screen"]
    print(f"first screen (1280 x 800): verdict {fs['verdict']['top']:.0f} to {fs['verdict']['bottom']:.0f} px, key "
          f"table {fs['key']['top']:.0f} to {fs['key']['bottom']:.0f} px down and {fs['key']['right']:.0f} px across: "
          f"{'within' if fs['within'] else 'NOT within'} the screen")
    print(f"page width at 800 px: {got['width_800']} px ({'no' if got['width_800'] <= 800 else 'a'} sideways scroll)")
    print(f"images: {got['images']}, not loaded: {len(got['broken_images'])}")
    print(f"inspector A/B with the key f: {got['ab_flip']}; a variant image after Tab and Enter shows the reference: "
          f"{got['swap_toggle']}")
    print(f"console and page errors: {len(got['errors'])}" + "".join(f"\n  {e}" for e in got["errors"]))
    ok = (fs["within"] and got["width_800"] <= 800 and not got["broken_images"] and not got["errors"]
          and got["ab_flip"] == ["reference", "variant"] and got["swap_toggle"] is True)
    print("all checks hold" if ok else "a check FAILS")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
