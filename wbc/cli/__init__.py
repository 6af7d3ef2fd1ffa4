"""The ``wbc`` command line (``[project.scripts] wbc = "wbc.cli:main"``)."""

from wbc.cli.main import main

__all__ = ["main"]
