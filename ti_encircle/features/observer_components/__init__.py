"""The observers' error components (``output.observer_components``): both backends' records and figures."""
