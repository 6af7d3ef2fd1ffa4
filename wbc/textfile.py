"""Bounded reading of the files a user names (scenarios, robot descriptions, MJCF, configs): at
most :data:`MAX_BYTES` are read (``/dev/zero`` or a huge file is refused, not loaded), and every
failure — unreadable, a directory, too large, not UTF-8, not TOML, nested too deep for the
parser — is one :class:`~wbc.errors.ConfigError` line naming the file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from wbc.errors import ConfigError

MAX_BYTES = 4 * 2**20              # 4 MiB: the largest shipped file (an MJCF) is ~100 kB


def read_bytes(path: str | Path, error: type[ConfigError] = ConfigError, key: str = "<file>",
               source: str | None = None) -> bytes:
    """The bytes of ``path``, read up to MAX_BYTES + 1; an ``error`` (named ``source`` or the
    path, key ``key``) if it cannot be read or is larger than MAX_BYTES."""
    source = str(path) if source is None else source
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except IsADirectoryError:
        raise error(source, key, "a readable file", "a directory") from None
    except (OSError, ValueError) as exc:       # ValueError: a NUL byte in the path
        raise error(source, key, "a readable file", getattr(exc, "strerror", None) or str(exc)) from None
    if len(data) > MAX_BYTES:
        raise error(source, key, f"a file of at most {MAX_BYTES} bytes", "a larger file (or a device)")
    return data


def load_toml(path: str | Path, error: type[ConfigError] = ConfigError, source: str | None = None,
              data: bytes | None = None) -> dict:
    """The TOML table of ``path`` (or of its already read ``data``), every failure one ``error``."""
    source = str(path) if source is None else source
    if data is None:
        data = read_bytes(path, error, source=source)
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(source, "<file>", "UTF-8 text", str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise error(source, "<file>", "valid TOML", str(exc)) from None
    except RecursionError:
        raise error(source, "<file>", "TOML nested less deep (the parser's recursion limit)",
                    "deeper nesting") from None
