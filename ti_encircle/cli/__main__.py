"""``python -m ti_encircle.cli``: the ``ti-encircle`` command."""

from .main import main_exit

main_exit()
