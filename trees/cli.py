"""The ``foldtree`` command line.

Each package contributes its subcommands through a ``register(subparsers)`` function in its own
``cli`` module. Those modules import only the standard library at module level, so that
``foldtree --help`` is instant; heavy imports happen inside the command handlers.

Exit codes: 0 success, 2 bad input (a message on stderr names the file and the problem),
1 any other foldtree failure.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from trees.exit_codes import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_INTERRUPTED

_COMMAND_MODULES = (
    "skeleton.cli",
    "baxter.cli",
    "trees.plan_cli",
    "trees.run_cli",
    "trees.cell_cli",
    "trees.dataset_cli",
    "vr_bridge.cli",
)

#: Commands that extract skeletons (and so need the compiled kernels).
_SKELETON_COMMANDS = frozenset({"skeleton", "sim", "run", "experiment", "propose", "plan"})


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="foldtree",
        description="Behaviour-tree driven human-robot collaboration for robotic cloth folding.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # that package has no commands (yet)
            raise
        module.register(sub)
    return parser


def _kernels_cached() -> bool:
    """Whether numba has cached any of the skeleton's compiled kernels (index files ``*.nbi``
    next to the sources, or under ``NUMBA_CACHE_DIR`` when that is set)."""
    import skeleton

    roots = [Path(skeleton.__file__).resolve().parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    return any(next(r.rglob("*.nbi"), None) is not None for r in roots if r.is_dir())


def _kernel_cache_dir() -> str:
    """Where numba caches the kernels: NUMBA_CACHE_DIR when set (skeleton sets it to a
    per-user directory when the package folder is read-only), else next to the sources."""
    import skeleton

    return os.environ.get("NUMBA_CACHE_DIR") or str(
        Path(skeleton.__file__).resolve().parent / "__pycache__"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if args.command in _SKELETON_COMMANDS and not _kernels_cached():
        # Why up front: the first skeleton of a fresh checkout takes 35-45 s (numba
        # compiles the kernels, then caches them); inside a run that silent minute looks like
        # a hang and trips the deadlines of whatever waits for the skeleton.
        print(
            "foldtree: first run of this checkout: compiling the skeleton's kernels once "
            f"(under a minute; cached in {_kernel_cache_dir()})",
            file=sys.stderr,
        )
        from skeleton.warmup import compile_kernels

        compile_kernels()
    from skeleton.errors import FoldtreeError, InputError

    try:
        code: int = args.handler(args)
    except InputError as exc:
        print(f"foldtree {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FoldtreeError as exc:
        print(f"foldtree {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"foldtree {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (``foldtree skeleton *.png --json | head``): not an error of
        # ours. Point stdout at devnull so the interpreter's final flush does not raise again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILURE
    return code


if __name__ == "__main__":
    sys.exit(main())
