"""One-pass post-processor of LIGGGHTS impact runs (Bourrier, Nicot & Darve 2010)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("granular-impact")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
