"""furniseg: segment modular furniture fronts into doors, drawers and open shelves."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("furniseg")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+local"
