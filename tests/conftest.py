"""Shared fixtures: ROS 2 stays on loopback with a test-specific domain, the skeleton's
compiled kernels are ready before the first test, py_trees' global blackboard is reset around
every test, and the real garment photos are located (or skipped)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs a fresh clone with no example database: derandomize there, so a landing does not
# depend on which random examples a run happens to draw (developers' runs stay random and
# keep exploring; a failure they find becomes an @example).
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

# Forced, not defaulted: a developer's exported SUBNET or a domain above ROS's safe range on
# Linux (0-101) must not send test discovery traffic onto the LAN.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
_domain = os.environ.get("ROS_DOMAIN_ID", "")
if not (_domain.isdigit() and 0 <= int(_domain) <= 101):
    # A domain per test run, so that parallel runs on one machine do not see each other.
    os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_PHOTOS = REPO_ROOT.parent / "shared" / "data" / "real_garments"


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile (or load) the skeleton's numba kernels before the first test: in a fresh clone
    (CI) compiling takes 35-45 s, which would otherwise land inside whichever test extracts a
    skeleton first and trip its deadline (a tree rig's 30 s, a ROS wait). A session hook, not
    a fixture: a fixture runs inside the first test's pytest-timeout, and on a loaded machine
    a compile past it failed that fixture and so every test of the session."""
    from skeleton.warmup import compile_kernels

    compile_kernels()


@pytest.fixture(autouse=True)
def _reset_py_trees_blackboard() -> Iterator[None]:
    import py_trees

    py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=100)
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
    py_trees.blackboard.Blackboard.disable_activity_stream()


@pytest.fixture(scope="session")
def real_photos_dir() -> Path:
    """The CC0 photos in ../shared/data/real_garments; skips when the folder is absent."""
    if not (SHARED_PHOTOS / "manifest.csv").is_file():
        pytest.skip(f"real garment photos not found at {SHARED_PHOTOS}")
    return SHARED_PHOTOS


@pytest.fixture
def browser() -> Iterator[object]:
    """A headless Chromium (``tests/vr_bridge/browser.py``); skips where none can be found."""
    from tests.vr_bridge.browser import new_browser, quit_browser

    driver = new_browser()
    try:
        yield driver
    finally:
        quit_browser(driver)
