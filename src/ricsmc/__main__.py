"""``python -m ricsmc``: the command line (the same as the ``ricsmc`` script)."""

from .cli import main

main()
