"""The installed version of forcechain (a leaf: modules read it here rather than from the package root)."""
from importlib.metadata import PackageNotFoundError, version as _v

try:
    __version__ = _v("forcechain")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"
