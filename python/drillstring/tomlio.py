"""Reading TOML input files defensively: whatever the file holds, the result is a nested dict
of plain TOML values or a :class:`~drillstring.errors.ConfigError` naming the file (and the key,
where there is one) -- never a hang, a ``UnicodeDecodeError``, an ``OverflowError`` or a
``RecursionError``.

What is refused (limits in ``docs/limits.md``):

* a path that is not a regular file (a directory, a FIFO, a device, a socket), checked on the
  open descriptor before reading, so a FIFO never blocks;
* a file larger than :data:`MAX_TOML_BYTES`;
* bytes that are not UTF-8 (the line and column are named);
* invalid TOML;
* tables or arrays nested deeper than :data:`MAX_DEPTH` levels;
* integers outside the 64-bit range the TOML specification requires (``[-2^63, 2^63)``) --
  such a value cannot be a number of this package either.
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .errors import ConfigError, shorten

__all__ = ["MAX_DEPTH", "MAX_TOML_BYTES", "check_toml_values", "parse_toml", "read_toml",
           "regular_file_fd"]  # fmt: skip

#: Largest input file read, bytes (a configuration or study file is a few kB).
MAX_TOML_BYTES = 4 * 1024 * 1024
#: Deepest nesting of tables and arrays accepted (the deepest valid file has 4 levels).
MAX_DEPTH = 16
_INT64 = (-(2**63), 2**63 - 1)

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> str | None:
    """What a non-regular file is (``"a directory"``, ...), or None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    return next((text for test, text in _KINDS if test(mode)), "not a regular file")


def regular_file_fd(path: str | Path, what: str) -> int:
    """Open ``path`` for reading and return the descriptor, refusing anything but a regular
    file without blocking (``O_NONBLOCK``: opening a FIFO does not wait for a writer).

    Raises :class:`ConfigError` naming ``what`` and the path.
    """
    name = shorten(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    try:
        kind = _not_regular(os.fstat(fd).st_mode)
    except OSError as exc:
        os.close(fd)
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if kind is not None:
        os.close(fd)
        raise ConfigError(f"{what} {name!r} is {kind}, not a file")
    return fd


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table of the TOML file ``path``, checked as the module docstring says.

    ``what`` says what the file should hold (``"configuration"``, ``"study"``); every
    :class:`ConfigError` names the file, and the key where there is one (its ``field``).
    """
    fd = regular_file_fd(path, what)
    name = shorten(str(path))
    with os.fdopen(fd, "rb") as fh:
        try:
            data = fh.read(MAX_TOML_BYTES + 1)
        except OSError as exc:
            raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if len(data) > MAX_TOML_BYTES:
        raise ConfigError(
            f"{what} {name!r} is larger than {MAX_TOML_BYTES // 1024 // 1024} MiB; not a"
            f" {what} file"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(
            f"{name}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}, column"
            f" {column}); TOML files are UTF-8"
        ) from None
    try:
        return parse_toml(text)
    except ConfigError as exc:
        raise type(exc)(
            f"{name}: {exc}", field=exc.field, value=exc.value, allowed=exc.allowed
        ) from None


def parse_toml(text: str) -> dict[str, Any]:
    """Parse TOML text and check its values (:func:`check_toml_values`); errors are
    :class:`ConfigError`."""
    if len(text) > MAX_TOML_BYTES:
        raise ConfigError(f"TOML text longer than {MAX_TOML_BYTES // 1024 // 1024} MiB")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {shorten(str(exc), 200)}") from None
    except RecursionError:  # tomllib recurses into nested arrays and inline tables
        key, where = _locate(text, _too_deep(text))
        raise ConfigError(
            f"{where}arrays or inline tables nested deeper than {MAX_DEPTH} levels",
            field=key,
            allowed=f"at most {MAX_DEPTH} levels of nesting",
        ) from None
    except ValueError:  # an integer literal beyond Python's int-from-string digit limit
        match = re.search(r"\d{4000,}", text)
        key, where = _locate(text, match.start() if match else None)
        raise ConfigError(
            f"{where}an integer of more than 4000 digits is out of range: allowed integers in"
            " [-2^63, 2^63)",
            field=key,
            allowed="a 64-bit integer",
        ) from None
    check_toml_values(data)
    return data


def _too_deep(text: str) -> int | None:
    """Offset where brackets and braces outside strings first nest deeper than
    :data:`MAX_DEPTH` (None if they never do)."""
    depth, quote, i = 0, "", 0
    while i < len(text):
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 1
            elif c == quote:
                quote = ""
        elif c in "\"'":
            quote = c
        elif c == "#":
            i = text.find("\n", i)
            if i < 0:
                return None
        elif c in "[{":
            depth += 1
            if depth > MAX_DEPTH + 1:  # a table header adds one level on its line
                return i
        elif c in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return None


def _locate(text: str, pos: int | None) -> tuple[str | None, str]:
    """The dotted key (table header and key) and ``"line N, key K: "`` of offset ``pos``."""
    if pos is None:
        return None, ""
    before = text[:pos]
    line = before.count("\n") + 1
    keys = re.findall(r"^[ \t]*([A-Za-z0-9_.\-\"' ]+?)[ \t]*=", before, flags=re.M)
    tables = re.findall(r"^[ \t]*\[\[?([^\[\]\n]+)\]", before, flags=re.M)
    parts = [p.strip().strip("\"'") for p in (tables[-1:] + keys[-1:])]
    key = ".".join(p for p in parts if p) or None
    return key, f"line {line}{', key ' + shorten(key) if key else ''}: "


def check_toml_values(data: Mapping[str, Any]) -> None:
    """Raise :class:`ConfigError` naming the key if ``data`` nests deeper than
    :data:`MAX_DEPTH` or holds an integer outside the 64-bit range. Iterative, so it cannot
    overflow the stack itself."""
    stack: list[tuple[str, Any, int]] = [("", data, 0)]
    while stack:
        key, value, depth = stack.pop()
        if isinstance(value, Mapping):
            items = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            items = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
        else:
            if isinstance(value, int) and not isinstance(value, bool):
                if not _INT64[0] <= value <= _INT64[1]:
                    digits = len(str(abs(value))) if abs(value) < 10**4000 else "> 4000"
                    raise ConfigError(
                        f"{shorten(key)} = an integer of {digits} digits is out of range:"
                        " allowed integers in [-2^63, 2^63)",
                        field=key,
                        allowed="a 64-bit integer",
                    )
            continue
        if depth >= MAX_DEPTH and items:
            raise ConfigError(
                f"{shorten(key)}: tables or arrays nested deeper than {MAX_DEPTH} levels",
                field=key,
                allowed=f"at most {MAX_DEPTH} levels of nesting",
            )
        stack.extend((k, v, depth + 1) for k, v in items)
