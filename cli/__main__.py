"""``python -m briq.cli`` runs the ``briq`` command."""

from briq.cli.main import main

main()
