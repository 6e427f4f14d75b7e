"""Writing a cell file back: a TOML dumper for the cell's own shape (``baxter.cell`` writes it
with :func:`baxter.atomic_file.write_atomic`).

Why our own dumper: the standard library reads TOML (``tomllib``) but does not write it, and a
cell file holds only tables of strings, booleans, numbers and (nested) lists of them: forty
lines cover that exactly, without a dependency. Floats are written with ``repr`` (the shortest
text that reads back to the same double), so a written cell loads to equal values.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import numpy as np

from skeleton.errors import InputError

_BARE_KEY_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


def _key(name: str) -> str:
    return name if name and set(name) <= _BARE_KEY_CHARS else _string(name)


def _string(text: str) -> str:
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    out = out.replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r")
    return f'"{out}"'


def _value(value: object, where: str) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):  # numpy's floats too: written as plain floats
        number = float(value)
        if not math.isfinite(number):
            raise InputError(f"{where}: {number!r} cannot be written to a cell file")
        return repr(number)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    raise InputError(f"{where}: a {type(value).__name__} cannot be written to a cell file")


def dumps_toml(doc: Mapping[str, object], *, header: str = "") -> str:
    """``doc`` (nested mappings of scalars and lists) as TOML text; ``header`` lines become
    ``#`` comments at the top."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]

    def table(prefix: str, body: Mapping[str, object]) -> None:
        scalars = [(k, v) for k, v in body.items() if not isinstance(v, Mapping)]
        tables = [(k, v) for k, v in body.items() if isinstance(v, Mapping)]
        if prefix and (scalars or not tables):
            lines.extend(["", f"[{prefix}]"])
        for k, v in scalars:
            lines.append(f"{_key(k)} = {_value(v, f'{prefix}.{k}' if prefix else k)}")
        for k, v in tables:
            table(f"{prefix}.{_key(k)}" if prefix else _key(k), v)

    table("", doc)
    return "\n".join(lines).lstrip("\n") + "\n"
