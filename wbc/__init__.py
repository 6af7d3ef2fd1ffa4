"""wbc: compare whole-body controllers of humanoid robots on identical MuJoCo experiments."""

from wbc.errors import WbcError

__version__ = "0.1.0"
__all__ = ["WbcError", "__version__"]
