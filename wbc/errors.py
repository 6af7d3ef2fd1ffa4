"""One exception base for the package; each subclass names the bad input."""

from __future__ import annotations

from pathlib import Path


def shown_path(source: str) -> str:
    """``source`` as a message names it: a file of the project (a shipped scenario or model)
    relative to the project, never by its absolute machine path; anything else as given."""
    p = Path(source)
    if not p.is_absolute():
        return source
    try:
        return p.resolve().relative_to(Path(__file__).resolve().parent.parent).as_posix()
    except (ValueError, OSError):
        return source


class WbcError(Exception):
    """Base of every error wbc raises on purpose. Its message is one line meant for a user."""


class ConfigError(WbcError):
    """A configuration value is wrong: the message names the file, the key path and the allowed values."""

    def __init__(self, source: str, key: str, expected: str, given: object = None, *, missing=False,
                 hint: str = ""):
        self.source, self.key, self.expected, self.given = source, key, expected, given
        source = shown_path(source)
        if missing:
            msg = f"{source}: {key}: missing; expected {expected}"
        else:
            msg = f"{source}: {key}: expected {expected}, got {given!r}"
        super().__init__(msg + (f"; {hint}" if hint else ""))

    @classmethod
    def unknown_key(cls, source: str, path: str, key: str, allowed) -> ConfigError:
        """The error of an unknown key ``path`` (its last part ``key``): the allowed keys and, when
        one is close (:func:`difflib.get_close_matches`), ``did you mean 'x'?``."""
        import difflib

        allowed = [str(a) for a in allowed]
        close = difflib.get_close_matches(str(key), allowed, n=1)
        return cls(source, path, f"a known key ({', '.join(allowed)})", "unknown key",
                   hint=f"did you mean {close[0]!r}?" if close else "")


class ScenarioError(ConfigError):
    """A scenario file is malformed."""


class RobotDescriptionError(ConfigError):
    """A robot description (models/<robot>.toml) is malformed or names what the MJCF lacks."""


class ModelMismatchError(WbcError):
    """MuJoCo and Pinocchio built different robots from one MJCF (names the versions and by how much)."""


class ControllerNotFoundError(WbcError):
    """No controller is registered under that name; the message lists the registered ones."""


class PluginLoadError(WbcError):
    """A controller plugin named in the `wbc.controllers` entry-point group failed to import."""
