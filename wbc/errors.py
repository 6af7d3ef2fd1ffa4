"""One exception base for the package; each subclass names the bad input."""


class WbcError(Exception):
    """Base of every error wbc raises on purpose. Its message is one line meant for a user."""


class ConfigError(WbcError):
    """A configuration value is wrong: the message names the file, the key path and the allowed values."""

    def __init__(self, source: str, key: str, expected: str, given: object = None, *, missing=False):
        self.source, self.key, self.expected, self.given = source, key, expected, given
        if missing:
            msg = f"{source}: {key}: missing; expected {expected}"
        else:
            msg = f"{source}: {key}: expected {expected}, got {given!r}"
        super().__init__(msg)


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
