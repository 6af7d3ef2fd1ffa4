"""``python -m wbc.cli``: the ``wbc`` command."""

from wbc.cli.main import main

main()
