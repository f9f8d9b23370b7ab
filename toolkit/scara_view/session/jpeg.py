"""JPEG frames decoded by libjpeg-turbo through simplejpeg: OpenCV's pixels for less CPU.

A replay is bound by decoding its frames (`pipeline.replay.prefetch`).
OpenCV 5's ``cv2.imdecode`` and libjpeg-turbo's own decoder give the same
pixels on every file tested (both use libjpeg-turbo's accurate integer IDCT
and smooth chroma upsampling), but OpenCV's costs more: at 1920x1440, 7.7
against 6.4 ms of CPU a frame with the replay's heap settings
(`pipeline.heap`), and 13-15 against 6.4 ms without them, where OpenCV's
8 MB result takes 2 400 page faults a frame and simplejpeg's numpy array 12.
`decode_jpeg` takes libjpeg-turbo's path and declines, returning
None, wherever OpenCV's result could differ, so that `frames.decode` gives
OpenCV's answer there:

- bytes that libjpeg-turbo reports as damaged (truncated, corrupt data): it
  raises even for a warning (``strict``), and OpenCV then decides whether
  the frame decodes, as before;
- an Exif orientation other than 1 (or one that cannot be read), which
  OpenCV applies (it rotates or mirrors the image) and libjpeg-turbo does not.

``tests/session/test_jpeg.py`` holds the two decoders to the same pixels over
chroma subsamplings, grey, CMYK, progressive and restart-marker files, odd
sizes and the sessions' own frames.
"""

from __future__ import annotations

import io

import numpy as np
import simplejpeg

#: The Exif segment's identifier; OpenCV reads an orientation only from such a segment.
_EXIF = b"Exif\x00\x00"
_ORIENTATION = 0x0112


def exif_orientation(data: bytes) -> int | None:
    """The Exif orientation of JPEG bytes: 1 when they have none, None when it cannot be read."""
    if data.find(_EXIF) < 0:  # no Exif segment: nothing to rotate (the usual camera frame)
        return 1
    from PIL import Image, UnidentifiedImageError  # Pillow comes with scikit-image

    try:
        with Image.open(io.BytesIO(data)) as im:
            value = im.getexif().get(_ORIENTATION, 1)
    except (OSError, UnidentifiedImageError, ValueError, SyntaxError):
        return None
    return value if isinstance(value, int) else None


def decode_jpeg(data: bytes) -> np.ndarray | None:
    """BGR uint8 pixels of JPEG bytes, exactly as ``cv2.imdecode(..., cv2.IMREAD_COLOR)``
    gives them, or None where this decoder leaves the answer to OpenCV (above)."""
    if exif_orientation(data) != 1:
        return None
    try:
        return simplejpeg.decode_jpeg(data, colorspace="BGR", strict=True)
    except Exception:  # damaged (ValueError) or anything else: OpenCV's own rules decide
        return None
