"""``python -m scara_view`` is the ``scara-view`` command."""

from scara_view.cli.main import main

main()
