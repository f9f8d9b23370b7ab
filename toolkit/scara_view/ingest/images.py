"""ROS image messages -> frame files.

* ``sensor_msgs/CompressedImage``: the bytes are written as they are (no
  re-encoding). The file type comes from the bytes themselves (JPEG, PNG,
  BMP, TIFF); the ``format`` field is free text that writers fill in many
  ways (``"jpeg"``, ``"png"``, ``"bgr8; jpeg compressed bgr8"``) and is only
  used to say what an unknown payload claimed to be.
* ``sensor_msgs/Image``: the pixels become a lossless PNG. Rows are read
  ``step`` bytes apart (drivers pad rows), 16-bit data honours
  ``is_bigendian``, colour is stored as OpenCV's BGR order, Bayer mosaics are
  demosaiced to colour (the detectors need colour) and 16-bit images stay
  16-bit.

ROS names a Bayer pattern by its first two rows read left to right
(``bayer_rggb8``: R G / G B). OpenCV's two-letter codes name it by the
second row's second and third pixels, the other way round
(``COLOR_BayerBG2BGR`` is ROS's ``rggb``); its four-letter codes follow
ROS's reading. The table below uses the four-letter names where this OpenCV
has them.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..session.frames import decode

_MAGIC = (
    (b"\xff\xd8\xff", ".jpg"),
    (b"\x89PNG\r\n\x1a\n", ".png"),
    (b"BM", ".bmp"),
    (b"II*\x00", ".tif"),
    (b"MM\x00*", ".tif"),
)


def _bayer(four: str, two: str) -> int:
    return getattr(cv2, f"COLOR_Bayer{four}2BGR", getattr(cv2, f"COLOR_Bayer{two}2BGR"))


# encoding -> (numpy dtype, channels, cv2 conversion to BGR or None)
_BAYER = {"rggb": _bayer("RGGB", "BG"), "bggr": _bayer("BGGR", "RG"),
          "gbrg": _bayer("GBRG", "GR"), "grbg": _bayer("GRBG", "GB")}
ENCODINGS: dict[str, tuple[np.dtype, int, int | None]] = {
    "bgr8": (np.uint8, 3, None),
    "rgb8": (np.uint8, 3, cv2.COLOR_RGB2BGR),
    "bgra8": (np.uint8, 4, None),
    "rgba8": (np.uint8, 4, cv2.COLOR_RGBA2BGRA),
    "mono8": (np.uint8, 1, None),
    "8uc1": (np.uint8, 1, None),
    "8uc3": (np.uint8, 3, None),
    "8uc4": (np.uint8, 4, None),
    "mono16": (np.uint16, 1, None),
    "16uc1": (np.uint16, 1, None),
    "bgr16": (np.uint16, 3, None),
    "rgb16": (np.uint16, 3, cv2.COLOR_RGB2BGR),
    "yuv422": (np.uint8, 2, cv2.COLOR_YUV2BGR_UYVY),
    "uyvy": (np.uint8, 2, cv2.COLOR_YUV2BGR_UYVY),
    "yuv422_yuy2": (np.uint8, 2, cv2.COLOR_YUV2BGR_YUY2),
    "yuyv": (np.uint8, 2, cv2.COLOR_YUV2BGR_YUY2),
}
for _pat, _code in _BAYER.items():
    ENCODINGS[f"bayer_{_pat}8"] = (np.uint8, 1, _code)
    ENCODINGS[f"bayer_{_pat}16"] = (np.uint16, 1, _code)


class ImageError(ValueError):
    """A message that cannot become a frame (the caller adds the topic and time)."""


def compressed_suffix(data: bytes, fmt: str = "") -> str:
    """The frame file suffix of a CompressedImage payload, from its first bytes.

    Raises
    ------
    ImageError
        The payload is empty or not JPEG, PNG, BMP or TIFF (``format`` is quoted).
    """
    if not data:
        raise ImageError(f"empty image data (format {fmt!r})")
    for magic, suffix in _MAGIC:
        if data.startswith(magic):
            return suffix
    hint = ""
    if "compresseddepth" in fmt.lower().replace(" ", ""):
        hint = ": a compressedDepth image is a depth map, not a camera frame"
    raise ImageError(f"the data is not a JPEG, PNG, BMP or TIFF image (format {fmt!r}, "
                     f"first bytes {data[:8].hex(' ')}){hint}")


def raw_to_array(height: int, width: int, encoding: str, step: int, data, bigendian: bool = False
                 ) -> np.ndarray:
    """The pixels of a ``sensor_msgs/Image`` as an OpenCV array (BGR order, demosaiced).

    Parameters
    ----------
    height, width : int
    encoding : str
        A ROS encoding name (case does not matter); see `ENCODINGS`.
    step : int
        Bytes from one row to the next (at least ``width * bytes per pixel``).
    data : bytes or ndarray of uint8
    bigendian : bool
        Byte order of 16-bit samples.

    Returns
    -------
    ndarray
        ``(H, W)`` or ``(H, W, 3|4)``, uint8 or uint16.

    Raises
    ------
    ImageError
        An unknown encoding, a step shorter than a row, too little data.
    """
    enc = encoding.strip().lower()
    if enc not in ENCODINGS:
        raise ImageError(f"encoding {encoding!r} is not supported (supported: "
                         f"{', '.join(sorted(ENCODINGS))})")
    dtype, channels, code = ENCODINGS[enc]
    dtype = np.dtype(dtype)
    if height <= 0 or width <= 0:
        raise ImageError(f"image of size {width}x{height}")
    row = width * channels * dtype.itemsize
    if step == 0:
        step = row  # some writers leave step unset for unpadded rows
    if step < row:
        raise ImageError(f"step {step} is shorter than a row of {width} {encoding} pixels ({row} bytes)")
    buf = np.frombuffer(memoryview(data), dtype=np.uint8)
    if buf.size < step * (height - 1) + row:
        raise ImageError(f"{buf.size} bytes of data for {height} rows of step {step}")
    if buf.size < step * height:
        buf = np.concatenate([buf, np.zeros(step * height - buf.size, np.uint8)])
    rows = buf[: step * height].reshape(height, step)[:, :row]
    arr = np.ascontiguousarray(rows).view(dtype.newbyteorder(">" if bigendian else "<"))
    arr = arr.astype(dtype, copy=False)  # native byte order
    arr = arr.reshape(height, width, channels) if channels > 1 else arr.reshape(height, width)
    if code is not None:
        arr = cv2.cvtColor(arr, code)
    return arr


def raw_to_png(height: int, width: int, encoding: str, step: int, data, bigendian: bool = False
               ) -> bytes:
    """A ``sensor_msgs/Image`` as lossless PNG bytes (see `raw_to_array`)."""
    arr = raw_to_array(height, width, encoding, step, data, bigendian)
    ok, png = cv2.imencode(".png", arr)
    if not ok:
        raise ImageError(f"OpenCV cannot write a {encoding} image as PNG")
    return png.tobytes()


def decoded_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` of encoded image bytes, or None when they do not decode."""
    img, _ = decode(data, "frame")  # as the session reads it
    return None if img is None else (img.shape[1], img.shape[0])
