"""gripforce: the maximum process force a grip can take, from two GelSight tactile images."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gripforce")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
