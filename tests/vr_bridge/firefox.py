"""Headless Firefox for the page tests: Debian's ``firefox-esr`` driven over Marionette, its own
remote protocol (``marionette_driver``, Mozilla's client), because Debian ships no
geckodriver and nothing may be downloaded here.

:class:`FirefoxPage` offers the few calls the page tests make of a Selenium driver
(``get``, ``execute_script``, clicking an element by id, screenshots), so the same scripted
person drives either browser. Scripts run in the page's own scope (``sandbox=None``), so they
see what the page puts on ``window`` (``consoleUI``, ``Foldtree``).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from typing import Any

import pytest

FIREFOX = "/usr/bin/firefox-esr"


def missing_firefox() -> str:
    """Why no Firefox test can run here ("" when one can)."""
    try:
        import marionette_driver  # noqa: F401
    except ImportError:
        return "marionette_driver is not installed (pip install -e '.[dev]')"
    if shutil.which(FIREFOX) is None:
        return f"{FIREFOX} is missing (apt-get install firefox-esr)"
    return ""


class FirefoxPage:
    """One headless Firefox with a fresh profile (see the module docstring)."""

    def __init__(self, *, width: int = 1366, height: int = 768) -> None:
        why = missing_firefox()
        if why:
            pytest.skip(f"no Firefox: {why}")
        from marionette_driver.marionette import Marionette

        self._log_dir = tempfile.mkdtemp(prefix="foldtree-firefox-")
        self._m = Marionette(
            host="127.0.0.1",
            port=0,
            bin=FIREFOX,
            headless=True,
            gecko_log=os.path.join(self._log_dir, "gecko.log"),  # not into the working directory
        )
        self._m.start_session()
        self._m.set_window_rect(width=width, height=height)

    def get(self, url: str) -> None:
        self._m.navigate(url)

    def execute_script(self, script: str, *args: Any) -> Any:
        return self._m.execute_script(script, script_args=list(args), sandbox=None)

    def click(self, element_id: str) -> None:
        from marionette_driver.by import By

        self._m.find_element(By.ID, element_id).click()

    def press(self, key: str) -> None:
        """A key press on the page (what the console's shortcuts listen to)."""
        from marionette_driver.marionette import Actions

        chain = Actions(self._m).sequence("key", "keyboard")
        chain.key_down(key).key_up(key).perform()

    def get_screenshot_as_png(self) -> bytes:
        png: bytes = self._m.screenshot(format="binary")
        return png

    @property
    def user_agent(self) -> str:
        return str(self.execute_script("return navigator.userAgent"))

    def quit(self) -> None:
        try:
            self._m.delete_session()
        finally:
            self._m.cleanup()
            shutil.rmtree(self._log_dir, ignore_errors=True)
