"""The compiled kernels' cache: next to the sources when writable, else a per-user directory."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import skeleton
from skeleton.kernel_cache import (
    CACHE_SUBDIR,
    numba_cache_dir,
    source_cache_writable,
    user_cache_root,
)

PACKAGE_DIR = Path(skeleton.__file__).resolve().parent


def _never(_path: Path) -> bool:
    return False


def _always(_path: Path) -> bool:
    return True


def test_a_writable_package_keeps_numbas_cache_next_to_the_sources(tmp_path: Path) -> None:
    assert numba_cache_dir(tmp_path, {}, writable=_always) is None


def test_a_read_only_package_caches_under_the_xdg_cache_home(tmp_path: Path) -> None:
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    got = numba_cache_dir(tmp_path, env, writable=_never, platform="linux", home=tmp_path)
    assert got == tmp_path / "xdg" / "foldtree" / "numba"


def test_without_xdg_cache_home_or_with_a_relative_one_the_cache_is_under_dot_cache(
    tmp_path: Path,
) -> None:
    for env in ({}, {"XDG_CACHE_HOME": "relative/dir"}):
        got = numba_cache_dir(tmp_path, env, writable=_never, platform="linux", home=tmp_path)
        assert got == tmp_path / ".cache" / CACHE_SUBDIR


def test_the_platform_cache_directories_of_macos_and_windows(tmp_path: Path) -> None:
    assert user_cache_root({}, platform="darwin", home=tmp_path) == tmp_path / "Library/Caches"
    local = str(tmp_path / "Local")
    assert user_cache_root({"LOCALAPPDATA": local}, platform="win32", home=tmp_path) == Path(local)
    assert user_cache_root({}, platform="win32", home=tmp_path) == tmp_path / "AppData/Local"


def test_a_numba_cache_dir_the_user_set_is_left_alone(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    assert numba_cache_dir(tmp_path, env, writable=_never) is None


def test_the_writability_check_reads_the_pycache_folder_when_it_exists(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A writable package with a read-only __pycache__ (numba writes into the latter).
    pycache = tmp_path / "__pycache__"
    pycache.mkdir()
    real_access = os.access

    def access(path: str | os.PathLike[str], mode: int) -> bool:
        return False if Path(path) == pycache else real_access(path, mode)

    monkeypatch.setattr(os, "access", access)
    assert not source_cache_writable(tmp_path)
    pycache.rmdir()
    assert source_cache_writable(tmp_path)


#: Run in a fresh interpreter on a read-only copy of the package: import it, compile one
#: kernel, say where NUMBA_CACHE_DIR points. Root writes through file permissions, so for
#: root the copy's folder is also reported unwritable by os.access (what any other user's
#: check sees on that folder).
_IMPORT_AND_COMPILE = """
import os, sys
copy = sys.argv[1]
if os.geteuid() == 0:
    real_access = os.access
    def access(path, mode, **kw):
        if mode & os.W_OK and os.path.abspath(path).startswith(copy):
            return False
        return real_access(path, mode, **kw)
    os.access = access
import numpy as np
import skeleton
from skeleton.mask_ops import fill_holes
assert os.path.dirname(skeleton.__file__).startswith(copy), skeleton.__file__
fill_holes(np.zeros((4, 4), np.uint8))
print(os.environ.get("NUMBA_CACHE_DIR", ""))
"""


def test_a_read_only_install_compiles_into_the_per_user_cache_not_the_package(
    tmp_path: Path,
) -> None:
    site = tmp_path / "site"
    copy = site / "skeleton"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    read_only = stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP
    for d in [copy, *(p for p in copy.rglob("*") if p.is_dir())]:
        d.chmod(read_only)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    try:
        done = subprocess.run(
            [sys.executable, "-c", _IMPORT_AND_COMPILE, str(copy)],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
    finally:
        for d in [copy, *(p for p in copy.rglob("*") if p.is_dir())]:
            d.chmod(stat.S_IRWXU)
    assert done.returncode == 0, done.stderr
    cache = tmp_path / "cache" / "foldtree" / "numba"
    assert done.stdout.strip() == str(cache)
    assert list(cache.rglob("mask_ops*.nbi")), sorted(p.name for p in cache.rglob("*"))
    assert not list(copy.rglob("*.nbi"))
