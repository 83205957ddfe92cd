"""The package's version (one place: the package, the CLI and written files read it)."""
__version__ = "0.1.0"
