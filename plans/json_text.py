"""Parsing JSON that a user hands in (plan files, decision files, a run's records).

Why one function: ``json.loads`` fails in three ways on malformed text: a syntax error
(``JSONDecodeError``), a number too long to convert (``ValueError``: more than
``sys.get_int_max_str_digits()`` digits) and nesting too deep for the decoder
(``RecursionError``). Each must reach the user as bad input naming the file, never as a
traceback.
"""

from __future__ import annotations

import json
from typing import Any

from skeleton.errors import SchemaError


def parse_json(text: str, *, source: str) -> Any:
    """``json.loads(text)``; raises :class:`SchemaError` starting with ``source`` (a file name,
    ``file:line``) for any malformed text, whatever its size or depth."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SchemaError(
            f"{source}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except ValueError as exc:
        raise SchemaError(f"{source}: not valid JSON ({str(exc).split(';')[0]})") from None
    except RecursionError:
        raise SchemaError(f"{source}: not valid JSON (nested too deeply)") from None
