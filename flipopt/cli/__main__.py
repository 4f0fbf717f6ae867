"""``python -m flipopt.cli``: the ``flipopt`` command."""

from flipopt.cli import console

console()
