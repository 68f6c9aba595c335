"""Open robotfb's HTML pages in a real headless browser and check them (tests and docs).

:func:`check_page` loads a page in Chromium (Debian's ``/usr/bin/chromium`` driven by
Playwright, a development dependency; WebGL by SwiftShader, so no GPU is needed) and reports
the console errors, every network request the page made (an offline page makes none), the
fraction of the 3-D view's pixels that show the robot (those that change when the robot alone
is hidden), and whether moving the time slider changes the picture (the robot's pose).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: where Debian installs Chromium (``apt-get install chromium``)
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]


#: shows or hides the robot (not the paths) in the page's viewer
_VISIBLE = (
    '() => { viewer.scene_tree.find(["meshcat", "robot"]).set_property("visible", %s); '
    "viewer.set_dirty(); }"
)


def chromium() -> str | None:
    """The Chromium executable, or None when neither it nor Playwright is installed."""
    try:
        import playwright  # noqa: F401
    except ImportError:
        return None
    return CHROMIUM if Path(CHROMIUM).is_file() else shutil.which("chromium")


@dataclass
class PageCheck:
    """What :func:`check_page` saw."""

    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    scene_fraction: float = 0.0  # pixels of the 3-D view that are the robot's (0 without one)
    slider_changes_pose: bool | None = None  # None: the page has no 3-D view
    title: str = ""


def _foreground(png: bytes) -> tuple[float, Any]:
    """Fraction of pixels differing from the image's most common colour, and the pixels."""
    import io

    import numpy as np
    from matplotlib import image

    img = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(np.int16)
    flat = img.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    bg = colours[counts.argmax()]
    differs = np.abs(flat - bg).sum(axis=1) > 30
    return float(differs.mean()), img


def check_page(
    path: str | Path,
    screenshot: str | Path | None = None,
    *,
    width: int = 1100,
    height: int = 760,
    full_page: bool = False,
) -> PageCheck:
    """Load ``path`` in headless Chromium and check it (module docstring); with
    ``screenshot`` a PNG of the page after load is written there."""
    import numpy as np
    from playwright.sync_api import sync_playwright

    exe = chromium()
    if exe is None:
        raise RuntimeError("no Chromium (apt-get install chromium) or no playwright")
    url = Path(path).resolve().as_uri()
    out = PageCheck()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, headless=True, args=ARGS)
        page = browser.new_page(viewport={"width": width, "height": height})
        page.on("console", lambda m: m.type == "error" and out.console_errors.append(m.text))
        page.on("pageerror", lambda e: out.console_errors.append(str(e)))

        def request(req: Any) -> None:
            if not req.url.startswith(("data:", "blob:", "about:")) and req.url != url:
                out.requests.append(req.url)

        page.on("request", request)
        page.goto(url + "#paused", wait_until="load")
        page.wait_for_timeout(800)
        out.title = page.title()
        frame: Any = page.main_frame
        if page.locator("iframe.robotfb-view").count():  # a report: the view in an iframe
            page.locator("iframe.robotfb-view").first.scroll_into_view_if_needed()
            frame = next(f for f in page.frames if f is not page.main_frame)
        pane = frame.locator("#meshcat-pane")
        if pane.count():
            frame.locator("#slider").wait_for()
            page.wait_for_timeout(500)
            _, img0 = _foreground(pane.screenshot())
            # the robot's pixels: those that change when the robot is hidden
            frame.evaluate(_VISIBLE % "false")
            page.wait_for_timeout(300)
            _, bare = _foreground(pane.screenshot())
            frame.evaluate(_VISIBLE % "true")
            page.wait_for_timeout(300)
            out.scene_fraction = float((np.abs(img0 - bare).sum(axis=2) > 30).mean())
            last = frame.locator("#slider").get_attribute("max") or "0"
            frame.locator("#slider").fill(str(int(int(last) * 0.6)))
            frame.locator("#slider").dispatch_event("input")
            page.wait_for_timeout(400)
            _, img1 = _foreground(pane.screenshot())
            changed = np.abs(img0.astype(int) - img1.astype(int)).sum(axis=2) > 30
            out.slider_changes_pose = bool(changed.mean() > 1e-3)
        if screenshot is not None:
            page.screenshot(path=str(screenshot), full_page=full_page)
        browser.close()
    return out
