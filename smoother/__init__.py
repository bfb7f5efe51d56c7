"""hydronav: post-mission navigation for underwater vehicles.

Frames: world ``n`` is a local North-East-Down frame, body ``b`` is
Forward-Right-Down (SNAME). ``R_nb`` rotates body vectors into the nav frame.
Time is integer nanoseconds inside; seconds only where a dt is computed.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hydronav")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = ["__version__"]
