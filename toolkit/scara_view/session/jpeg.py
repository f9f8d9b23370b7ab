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


def _exif_segment(data: bytes) -> bool | None:
    """Whether JPEG bytes have an Exif segment before their image data; None when their
    segments cannot be followed (then Pillow looks).

    JPEG's header is a run of segments, each ``FF``, a marker byte and, for most, a
    two-byte length; Exif is an APP1 segment (``FF E1``) that starts ``Exif\\0\\0``, and the
    image data starts at SOS (``FF DA``). Walking the few segments costs microseconds;
    searching the whole file for ``Exif`` costs 0.2 ms a 1920x1440 frame.
    """
    i, n = 2, len(data)  # after SOI
    while i + 4 <= n:
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker in (0xDA, 0xD9):  # start of scan, end of image: no Exif before the image
            return False
        if 0xD0 <= marker <= 0xD8 or marker == 0x01:  # markers without a length
            i += 2
            continue
        length = (data[i + 2] << 8) | data[i + 3]
        if length < 2:
            return None
        if marker == 0xE1 and data[i + 4:i + 10] == _EXIF:
            return True
        i += 2 + length
    return None


def exif_orientation(data: bytes) -> int | None:
    """The Exif orientation of JPEG bytes: 1 when they have none, None when it cannot be read."""
    if _exif_segment(data) is False:  # the usual camera frame: nothing to turn
        return 1
    from PIL import Image  # declared; scikit-image needs Pillow too

    try:
        with Image.open(io.BytesIO(data)) as im:
            value = im.getexif().get(_ORIENTATION, 1)
    except Exception:  # unreadable, or too large for Pillow: OpenCV decides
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
