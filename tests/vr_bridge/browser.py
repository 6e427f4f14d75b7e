"""Headless Chromium for the page tests (Debian's ``chromium`` and ``chromium-driver``, driven
by Selenium), and waiting on what a page shows.

Tests that need a browser take the ``browser`` fixture (``tests/conftest.py``) or call
:func:`new_browser`; they
skip, saying why, only when no Chromium, chromedriver or Selenium can be found (``.ci/run``
installs them). Every browser gets a fresh profile and loopback-only settings.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
DOCS = Path(__file__).resolve().parents[2] / "docs"

T = TypeVar("T")


def missing_browser() -> str:
    """Why no browser test can run here ("" when one can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[dev]')"
    for path in (CHROMIUM, CHROMEDRIVER):
        if shutil.which(path) is None:
            return f"{path} is missing (apt-get install chromium chromium-driver)"
    return ""


def new_browser(*, width: int = 1366, height: int = 768, touch: bool = False) -> Any:
    """A headless Chromium (Selenium ``webdriver.Chrome``); the caller quits it. ``touch``:
    emulate a touch screen of that size (a tablet: coarse pointer, touch events)."""
    why = missing_browser()
    if why:
        pytest.skip(f"no browser: {why}")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="foldtree-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        f"--user-data-dir={profile}",
        f"--window-size={width},{height}",
    ):
        options.add_argument(arg)
    if touch:
        metrics = {"width": width, "height": height, "pixelRatio": 1.0, "touch": True}
        options.add_experimental_option("mobileEmulation", {"deviceMetrics": metrics})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(20)
    driver._foldtree_profile = profile
    return driver


def quit_browser(driver: Any) -> None:
    try:
        driver.quit()
    finally:
        shutil.rmtree(getattr(driver, "_foldtree_profile", ""), ignore_errors=True)


def wait_for(
    condition: Callable[[], T | None], *, timeout_s: float = 30.0, what: str = "condition"
) -> T:
    """Poll ``condition`` until it returns something truthy (returned), or fail naming
    ``what``. Exceptions count as not yet (a page mid-render)."""
    deadline = time.monotonic() + timeout_s
    last: object = None
    while time.monotonic() < deadline:
        try:
            value = condition()
        except Exception as exc:
            last = exc
            value = None
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what} (last: {last!r})")


#: Set to 1 to refresh the screenshots in docs/images (otherwise they go to a temporary folder,
#: so a test run leaves the checkout as it was).
SCREENSHOTS_ENV = "FOLDTREE_DOCS_SCREENSHOTS"


def screenshot(driver: Any, name: str) -> Path:
    """A PNG of the page: into docs/images with ``FOLDTREE_DOCS_SCREENSHOTS=1`` (the docs show
    what the tests saw), else into a temporary folder. Stored with a 48-colour palette (about
    25-50 kB a page instead of 150-330 kB; text and status colours stay exact)."""
    import io

    from PIL import Image

    folder = (
        DOCS / "images" if os.environ.get(SCREENSHOTS_ENV) == "1" else Path(tempfile.gettempdir())
    )
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    image = Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")
    palette = image.quantize(colors=48, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE)
    palette.save(path, "PNG", optimize=True)
    return path
