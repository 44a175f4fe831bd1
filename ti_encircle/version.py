"""The package's version (the one ``pyproject.toml`` declares), importable without the package face."""

__version__ = "0.1.0"
