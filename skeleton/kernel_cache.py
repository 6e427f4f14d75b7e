"""Where numba caches the skeleton's compiled kernels.

Why: the pipeline's loops are numba kernels with ``cache=True``, which take 35-45 s to compile
and well under a second to load from the cache. numba keeps that cache next to the sources
(``skeleton/__pycache__``), which is right for a checkout; in a read-only install (system
site-packages, a container image) it cannot, and every start would compile again. Then the
cache goes to a per-user directory, ``foldtree/numba`` under the platform's cache directory
(``$XDG_CACHE_HOME``, else ``~/.cache`` on Linux; ``~/Library/Caches`` on macOS;
``%LOCALAPPDATA%`` on Windows), through ``NUMBA_CACHE_DIR``. A ``NUMBA_CACHE_DIR`` the user
set is left as it is.

:func:`configure_numba_cache` runs when the package is imported (``skeleton/__init__.py``),
before any of its modules defines a kernel: numba picks a kernel's cache directory when the
kernel is defined.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

#: The cache's folder under the platform's per-user cache directory.
CACHE_SUBDIR = Path("foldtree") / "numba"


def source_cache_writable(package_dir: Path) -> bool:
    """Whether numba can write its cache next to the sources: ``package_dir/__pycache__``
    when it exists, else ``package_dir`` (where it would be created)."""
    pycache = package_dir / "__pycache__"
    target = pycache if pycache.is_dir() else package_dir
    return os.access(target, os.W_OK | os.X_OK)


def user_cache_root(
    environ: Mapping[str, str], *, platform: str = sys.platform, home: Path | None = None
) -> Path:
    """The platform's per-user cache directory (``$XDG_CACHE_HOME`` only when absolute, as
    the XDG specification says)."""
    home = Path.home() if home is None else home
    if platform == "win32":
        local = environ.get("LOCALAPPDATA")
        return Path(local) if local else home / "AppData" / "Local"
    if platform == "darwin":
        return home / "Library" / "Caches"
    xdg = environ.get("XDG_CACHE_HOME", "")
    return Path(xdg) if os.path.isabs(xdg) else home / ".cache"


def numba_cache_dir(
    package_dir: Path,
    environ: Mapping[str, str],
    *,
    writable: Callable[[Path], bool] = source_cache_writable,
    platform: str = sys.platform,
    home: Path | None = None,
) -> Path | None:
    """The directory to give numba as ``NUMBA_CACHE_DIR``, or ``None`` to leave numba's
    choice alone (the user set one, or the sources' folder is writable)."""
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    if writable(package_dir):
        return None
    return user_cache_root(environ, platform=platform, home=home) / CACHE_SUBDIR


def configure_numba_cache() -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` when :func:`numba_cache_dir` says so; returns the directory
    set (``None``: unchanged).

    When numba was imported already (by another package), its configuration is reloaded so
    that the kernels defined from now on see the directory."""
    cache_dir = numba_cache_dir(Path(__file__).resolve().parent, os.environ)
    if cache_dir is None:
        return None
    os.environ["NUMBA_CACHE_DIR"] = str(cache_dir)
    if "numba" in sys.modules:
        from numba.core import config

        config.reload_config()
    return cache_dir


__all__ = [
    "CACHE_SUBDIR",
    "configure_numba_cache",
    "numba_cache_dir",
    "source_cache_writable",
    "user_cache_root",
]
