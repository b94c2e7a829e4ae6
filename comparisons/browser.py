"""A report page as a reader's browser shows it: headless Chromium driven by Playwright.

:func:`inspect_page` opens a page from its folder (no server) at the sizes a reader uses and
measures what the report promises: the verdict and the key table within the first 1280 x 800
screen, no sideways scrolling of the page at 800 px, every image loaded, the inspector's A/B flip
and a variant image's toggle working from the keyboard, no console error. The test suite and
``benchmarks/report_page.py`` (which also writes the screenshot ``docs/report.png``) both use it.

Needs the ``playwright`` package (a test dependency) and a Chromium: the system's (Debian's
``chromium``), never one downloaded by Playwright.
"""

from __future__ import annotations

import shutil
from pathlib import Path

#: Chromium's flags for a closed network, as root, without a display
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]


def find_chromium():
    """The path of a system Chromium, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


_IMAGES = """() => [...document.images].filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src)"""
_RECT = """(sel) => { const e = document.querySelector(sel); if (!e) return null;
                      const r = e.getBoundingClientRect();
                      return {top: r.top, bottom: r.bottom, left: r.left, right: r.right}; }"""


def inspect_page(path, *, screenshot=None, chromium=None):
    """Open ``path`` (an HTML file) and measure it.

    Returns
    -------
    dict
        ``errors`` (console errors, page errors and failed loads), ``broken_images`` (sources that
        did not load), ``first_screen`` (at 1280 x 800: the bounding boxes of ``#verdict`` and
        ``#key``, and whether both lie within the screen), ``width_800`` (the page's scroll width at
        800 px), ``ab_flip`` (the inspector's state after each press of ``f`` in a focused pane: it
        must alternate), ``swap_toggle`` (a variant image's state after Tab focus and Enter),
        ``images``. ``screenshot``: a path for the first 1280 x 800 screen.
    """
    from playwright.sync_api import sync_playwright

    url = Path(path).resolve().as_uri()
    out = {"errors": [], "broken_images": []}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium or find_chromium(), args=FLAGS)
        try:
            for width, height in ((1280, 800), (800, 900)):
                page = browser.new_page(viewport={"width": width, "height": height})
                page.on("console", lambda m: out["errors"].append(f"console {m.type}: {m.text}")
                        if m.type == "error" else None)
                page.on("pageerror", lambda e: out["errors"].append(f"page error: {e}"))
                page.on("requestfailed", lambda r: out["errors"].append(f"failed to load {r.url}"))
                page.goto(url, wait_until="load")
                out["broken_images"] += page.evaluate(_IMAGES)
                attr = page.get_attribute("html", "data-report-errors")
                if attr:
                    out["errors"].append(f"the page recorded {attr} error(s)")
                if width == 1280:
                    out["images"] = page.evaluate("() => document.images.length")
                    v, k = page.evaluate(_RECT, "#verdict"), page.evaluate(_RECT, "#key")
                    out["first_screen"] = {"verdict": v, "key": k, "within": bool(
                        v and k and v["top"] >= 0 and k["bottom"] <= height and k["right"] <= width
                        and v["right"] <= width)}
                    if screenshot:
                        Path(screenshot).parent.mkdir(parents=True, exist_ok=True)
                        page.screenshot(path=str(screenshot))
                    out["ab_flip"] = []
                    if page.query_selector("#inspector .pane"):
                        page.focus("#inspector .pane")
                        for _ in range(2):
                            page.keyboard.press("f")
                            out["ab_flip"].append(page.get_attribute("#inspector", "data-showing"))
                    out["swap_toggle"] = None
                    if page.query_selector(".swap"):
                        # Tab through the page from the top until a variant image has the focus
                        page.evaluate("() => document.activeElement && document.activeElement.blur()")
                        for _ in range(400):
                            page.keyboard.press("Tab")
                            if page.evaluate("() => document.activeElement.classList.contains('swap')"):
                                page.keyboard.press("Enter")
                                out["swap_toggle"] = page.evaluate(
                                    "() => document.activeElement.classList.contains('showref')")
                                break
                else:
                    out["width_800"] = page.evaluate("() => document.documentElement.scrollWidth")
                page.close()
        finally:
            browser.close()
    return out
