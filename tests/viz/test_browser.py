"""The browser lookup shared by the tests, `make test` and screenshots: found where one exists, one clear
line and a skip where none does, a failure under CI, and a screenshot of a page."""

from __future__ import annotations

from pathlib import Path

import browser
import numpy as np
import pytest
from PIL import Image

import piecewise_adaptive as pa
from piecewise_adaptive import viz
from piecewise_adaptive.viz import browser as viz_browser


@pytest.fixture
def nowhere(monkeypatch: pytest.MonkeyPatch) -> None:
    """A machine without any browser."""
    monkeypatch.setattr(viz_browser, "NAMES", ())
    monkeypatch.setattr(viz_browser, "PLACES", ())
    monkeypatch.setattr(viz_browser, "_playwright_own", lambda: None)
    monkeypatch.delenv(viz_browser.ENV, raising=False)
    monkeypatch.delenv("CI", raising=False)


@pytest.mark.usefixtures("nowhere")
def test_without_a_browser_one_line_says_how_and_the_tests_skip(capsys: pytest.CaptureFixture[str],
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    assert viz_browser.find() is None
    assert viz_browser.main([]) == 0
    said = capsys.readouterr().out
    assert said.count("\n") == 1
    assert said.startswith("browser tests will be skipped: ")
    assert "playwright install chromium" in said
    with pytest.raises(pytest.skip.Exception, match="to run the browser tests"):
        browser.require()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must run the browser tests"):
        browser.require()
    with pytest.raises(pa.VizError, match="no Chromium or Chrome"):
        viz_browser.screenshot(Path("page.html"), Path("shot.png"))


@pytest.mark.usefixtures("nowhere")
def test_an_explicit_browser_wins_and_a_wrong_one_is_named(monkeypatch: pytest.MonkeyPatch,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv(viz_browser.ENV, "/bin/sh")
    assert viz_browser.find() == Path("/bin/sh")
    monkeypatch.setenv(viz_browser.ENV, "/no/such/chrome")
    assert viz_browser.install() == (None, "PA_BROWSER=/no/such/chrome is not a file")
    viz_browser.main(["--install"])
    assert capsys.readouterr().out == "browser tests will be skipped: PA_BROWSER=/no/such/chrome is not a file\n"


@pytest.mark.slow  # a headless browser or a notebook kernel: 5–11 s
def test_a_screenshot_shows_the_scene(tmp_path: Path) -> None:
    browser.require()
    result = pa.load_scenario("thesis_case1_adaptive").replace(duration=1.0).run()
    page = viz.animate(result, tmp_path / "run.html")
    assert page is not None
    png = viz_browser.screenshot(page, tmp_path / "shot.png", seconds=0.5, size=(640, 480))
    image = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    assert image.shape == (480, 640, 3)
    red, blue = image[..., 0], image[..., 2]
    floor = (np.abs(red - blue) < 12) & (red > 120)  # light grey tiles; the background is blue
    arm = red > blue + 60  # the orange arm and its path
    assert floor.mean() > 0.2  # measured 47 % of the view
    assert arm.mean() > 0.001  # measured 0.33 %: thin 4 cm links 1 m long, seen whole


@pytest.mark.slow  # a headless browser or a notebook kernel: 5–11 s
def test_the_readme_pictures_script_writes_small_pictures(tmp_path: Path) -> None:
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    browser.require()
    script = Path(__file__).resolve().parents[2] / "examples" / "readme_pictures.py"
    done = subprocess.run([sys.executable, str(script), "--out", str(tmp_path), "--duration", "1"],  # noqa: S603
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    for name in ("ur5_payload_cycle.png", "thesis_case1_comparison.png", "ur5_browser.png"):
        size = (tmp_path / name).stat().st_size
        assert 5_000 < size < 150_000, (name, size)  # the 80 s pictures in docs/pictures: 25-75 kB
