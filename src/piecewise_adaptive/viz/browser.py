"""The one place that finds (or installs) a headless Chromium: for the browser tests, `make test` (which
runs ``python -m piecewise_adaptive.viz.browser --install`` first) and ``screenshot`` of a page.

Looks, in order, at $PA_BROWSER, Chromium or Chrome on the PATH and at their usual places (Linux,
macOS), then at Playwright's own Chromium. `python tests/browser.py --install` installs one where
none is found and installing can work: with apt-get as root on Debian (as CI runs), else with
`python -m playwright install chromium` (which downloads Playwright's build: it needs the network).
It never fails: without a browser it prints one line saying why the browser tests will be skipped
and how to enable them. Under CI (CI=true) a missing browser fails those tests instead
(``tests/browser.py``). Playwright drives the browser: it comes with the ``dev`` extra.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from piecewise_adaptive.errors import VizError

ENV = "PA_BROWSER"
NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
PLACES = (
    "/usr/bin/chromium", "/usr/lib/chromium/chromium", "/snap/bin/chromium",
    "/Applications/Chromium.app/Contents/MacOS/Chromium",
    "/Applications/Google Chrome.app/Contents/MacOS/Google Chrome",
)
#: headless with software WebGL (SwiftShader), as on a machine without a GPU
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run", "--disable-quic"]
HOW = (f"install Chromium or Chrome, or run '{Path(sys.executable).name} -m playwright install chromium', "
       f"or set {ENV}=/path/to/chrome")


def find() -> Path | None:
    """A Chromium or Chrome executable, or None."""
    explicit = os.environ.get(ENV)
    if explicit:
        return Path(explicit) if Path(explicit).is_file() else None
    for name in NAMES:
        found = shutil.which(name)
        if found:
            return Path(found)
    for place in PLACES:
        if Path(place).is_file():
            return Path(place)
    return _playwright_own()


def _playwright_own() -> Path | None:
    try:
        from playwright.sync_api import sync_playwright  # noqa: PLC0415 (only when no system browser)
    except ImportError:
        return None
    with sync_playwright() as p:
        path = Path(p.chromium.executable_path)
    return path if path.is_file() else None


def _debian_root() -> bool:
    return Path("/etc/debian_version").is_file() and shutil.which("apt-get") is not None and os.geteuid() == 0


def install() -> tuple[Path | None, str]:
    """Find a browser, else install one where that can work; (path or None, what happened)."""
    found = find()
    if found is not None:
        return found, f"browser tests use {found}"
    if os.environ.get(ENV):
        return None, f"{ENV}={os.environ[ENV]} is not a file"
    tried = []
    if _debian_root():
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
            subprocess.run(cmd, check=False, env=env, timeout=900)  # noqa: S603
        tried.append("apt-get install chromium")
    if find() is None:
        with contextlib.suppress(subprocess.TimeoutExpired):
            subprocess.run([sys.executable, "-m", "playwright", "install", "chromium"],
                           check=False, timeout=600, capture_output=True)
        tried.append("playwright install chromium")
    found = find()
    if found is not None:
        return found, f"browser tests use {found} (installed by {tried[-1]})"
    return None, f"no Chromium or Chrome found (tried {', '.join(tried)}); to run them, {HOW}"


def screenshot(page: Path, png: Path, seconds: float = 0.0, size: tuple[int, int] = (800, 600)) -> Path:
    """Write ``png``: the meshcat ``page`` (an HTML file of ``viz.animate``) at ``seconds`` [s] of its
    animation, ``size`` pixels; VizError without a browser or Playwright."""
    browser = find()
    if browser is None:
        raise VizError(f"no Chromium or Chrome to take a screenshot with: {HOW}")
    try:
        from playwright.sync_api import sync_playwright  # noqa: PLC0415 (a dev dependency)
    except ImportError as error:
        raise VizError("screenshots need Playwright: pip install playwright") from error
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=str(browser), args=ARGS, headless=True)
        try:
            view = chrome.new_page(viewport={"width": size[0], "height": size[1]})
            view.goto(Path(page).resolve().as_uri())
            view.wait_for_function("typeof viewer !== 'undefined' && viewer.animator !== undefined", timeout=60000)
            time.sleep(2.0)  # meshes and first frames
            view.evaluate(f"viewer.animator.play(); viewer.animator.seek({float(seconds)});"
                          " viewer.animator.pause(); viewer.set_dirty()")
            time.sleep(1.0)
            view.screenshot(path=str(png))
        finally:
            chrome.close()
    return Path(png)


def main(argv: list[str]) -> int:
    """``--install``: find or install; otherwise only find. Prints one line; always exits 0."""
    if "--install" in argv:
        path, said = install()
    else:
        path = find()
        said = f"browser tests use {path}" if path else f"no Chromium or Chrome found; to run them, {HOW}"
    print(said if path else f"browser tests will be skipped: {said}")  # noqa: T201 (its one line of output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
