"""``python -m robomodel.cli``: the same as the ``robomodel`` command."""

from robomodel.cli import main

main()
