"""Open a view's HTML in headless Chromium (selenium): screenshots for reports and docs, and tests.

Chromium comes from the system (Debian: ``apt-get install chromium chromium-driver``), selenium from
PyPI (the ``test`` extra). Nothing here is needed to write or open a view; it is for pictures of
the interactive page (WebGL) and for the browser tests.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["CHROMIUM_FLAGS", "find_chromium", "go_to_frame", "open_view", "screenshot", "start_chromium"]

#: flags for a quiet, offline, sandbox-free headless Chromium (software WebGL)
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
)


def find_chromium() -> tuple[str, str] | None:
    """Paths of ``chromium`` and ``chromedriver``, or None if either is missing."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    return (browser, driver) if browser and driver else None


def start_chromium(width: int = 1400, height: int = 1000) -> tuple[Any, str]:
    """A headless Chromium driven by selenium, with a fresh profile folder.

    Returns
    -------
    driver : selenium.webdriver.Chrome
    profile : str
        The profile folder; remove it after ``driver.quit()``.

    Raises
    ------
    RuntimeError
        If Chromium or chromedriver is not installed.
    ImportError
        If selenium is not installed.
    """
    found = find_chromium()
    if found is None:
        raise RuntimeError(
            "no chromium and chromedriver found (Debian: apt-get install chromium chromium-driver)"
        )
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="cablerobot-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = found[0]
    for flag in (*CHROMIUM_FLAGS, f"--window-size={width},{height}", f"--user-data-dir={profile}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(service=Service(found[1]), options=opts)
    except Exception:
        shutil.rmtree(profile, ignore_errors=True)
        raise
    driver.set_script_timeout(30)
    return driver, profile


def open_view(driver: Any, html: str | Path, timeout: float = 30.0) -> None:
    """Load a view's HTML and wait until plotly has drawn it.

    Raises
    ------
    TimeoutError
        If plotly has not drawn within ``timeout`` seconds.
    """
    driver.get(Path(html).resolve().as_uri())
    deadline = time.monotonic() + timeout
    ready = (
        "var g = document.querySelector('.js-plotly-plot');"
        "return !!(g && g._fullLayout && g._fullLayout.scene && g.data.length)"
    )
    while time.monotonic() < deadline:
        if driver.execute_script(ready):
            time.sleep(0.3)  # WebGL draws after the layout
            return
        time.sleep(0.1)
    raise TimeoutError(f"{html}: plotly did not draw within {timeout:g} s")


def go_to_frame(driver: Any, step: int) -> None:
    """Move an animation's time slider to ``step`` (what a click on that slider step does)."""
    driver.execute_async_script(
        """
        var done = arguments[arguments.length - 1];
        var g = document.querySelector('.js-plotly-plot');
        var s = g.layout.sliders[0].steps[arguments[0]];
        Plotly.animate(g, s.args[0], s.args[1]).then(function () { done(true); });
        """,
        int(step),
    )
    time.sleep(0.3)


def screenshot(
    html: str | Path, png: str | Path, *, width: int = 1400, height: int = 1000, frame: float | None = None
) -> Path:
    """A PNG of a view's HTML as Chromium shows it.

    Parameters
    ----------
    html, png : str or Path
    width, height : int
        Size of the picture, pixels (the figure is resized to the height).
    frame : float, optional
        For an animation: the slider position as a share of its length (0 first frame, 1 last).

    Returns
    -------
    Path
    """
    driver, profile = start_chromium(width, height)
    try:
        open_view(driver, html)
        driver.set_window_size(width, height)
        inner = int(driver.execute_script("return window.innerHeight"))
        if inner < height:  # the window's frame takes some: grow it so that the page gets `height`
            driver.set_window_size(width, 2 * height - inner)
        driver.execute_script(
            "document.body.style.margin = '0';"
            "Plotly.relayout(document.querySelector('.js-plotly-plot'), {height: arguments[0]})",
            height,
        )
        if frame is not None:
            n = driver.execute_script(
                "return document.querySelector('.js-plotly-plot').layout.sliders[0].steps.length"
            )
            go_to_frame(driver, round(min(max(frame, 0.0), 1.0) * (n - 1)))
        time.sleep(0.5)
        p = Path(png)
        driver.save_screenshot(str(p))
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    return p
