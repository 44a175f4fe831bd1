"""The ``ti-encircle`` command line: one module a command (``python -m ti_encircle.cli`` runs it)."""
