"""The package's version (one place: the package, the build, the CLI and written files read it)."""
__version__ = "0.2.0"
