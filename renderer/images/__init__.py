"""HDR environment images as input: header probing, decoding and layouts (no HTTP, no GL).

`probe_header(data)` reads only the header (format, dimensions, channels); `read_environment`
checks it against the limits and only then decodes, giving an `Environment`: linear float
RGB, either an equirect (H, 2H, 3) or six cube faces (6, N, N, 3) in our face order.
"""

from .environment import Environment, ImageLimits, read_environment
from .header import ImageError, ImageHeader, probe_header
from .layout import detect_layout

__all__ = [
    "Environment",
    "ImageError",
    "ImageHeader",
    "ImageLimits",
    "detect_layout",
    "probe_header",
    "read_environment",
]
