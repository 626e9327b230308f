"""``python -m dea_cli.cli``: the `dea` command."""

from ..entry import main

main()
