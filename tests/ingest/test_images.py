"""ROS image messages -> frame files: encodings, padded rows, byte order, Bayer patterns."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scara_view.ingest.images import ImageError, compressed_suffix, raw_to_array, raw_to_png

from ._bagwriter import encode_raw, mosaic

RNG = np.random.default_rng(4)
BGR = RNG.integers(0, 256, (6, 10, 3), dtype=np.uint8)


def _msg(arr: np.ndarray, pad: int = 0):
    """(height, width, step, data) of an array laid out as a ROS Image, rows padded by `pad` bytes."""
    h, w = arr.shape[:2]
    rows = np.ascontiguousarray(arr).reshape(h, -1).view(np.uint8).reshape(h, -1)
    if pad:
        rows = np.hstack([rows, np.full((h, pad), 0xEE, np.uint8)])
    return h, w, rows.shape[1], rows.tobytes()


@pytest.mark.parametrize("pad", [0, 6])
@pytest.mark.parametrize("encoding,expect", [
    ("bgr8", lambda b: b),
    ("rgb8", lambda b: b),
    ("mono8", lambda b: cv2.cvtColor(b, cv2.COLOR_BGR2GRAY)),
])
def test_8_bit_encodings_come_back_exactly(encoding, expect, pad):
    arr, _ = encode_raw(BGR, encoding)
    h, w, step, data = _msg(arr, pad)
    np.testing.assert_array_equal(raw_to_array(h, w, encoding, step, data), expect(BGR))


@pytest.mark.parametrize("big", [False, True])
@pytest.mark.parametrize("encoding", ["mono16", "16UC1"])
def test_16_bit_mono_keeps_16_bits_in_either_byte_order(encoding, big):
    g = RNG.integers(0, 65536, (5, 7), dtype=np.uint16)
    h, w, step, data = _msg(g.astype(">u2" if big else "<u2"), pad=2)
    out = raw_to_array(h, w, encoding, step, data, bigendian=big)
    assert out.dtype == np.uint16
    np.testing.assert_array_equal(out, g)
    png = cv2.imdecode(np.frombuffer(raw_to_png(h, w, encoding, step, data, big), np.uint8),
                       cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(png, g)  # lossless


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
@pytest.mark.parametrize("bits", [8, 16])
def test_bayer_patterns_give_the_right_colours(pattern, bits):
    """A flat orange scene mosaiced as ROS names the pattern must demosaic to orange, not blue."""
    flat = np.zeros((8, 8, 3), np.uint8)
    flat[:] = (30, 100, 200)  # B, G, R
    m = mosaic(flat, pattern)
    if bits == 16:
        m = m.astype(np.uint16) * 256
    h, w, step, data = _msg(m)
    out = raw_to_array(h, w, f"bayer_{pattern}{bits}", step, data)
    centre = out[2:6, 2:6].reshape(-1, 3)
    want = np.array([30, 100, 200]) * (256 if bits == 16 else 1)
    np.testing.assert_array_equal(centre, np.tile(want, (len(centre), 1)))


def test_padding_bytes_never_reach_the_image():
    h, w, step, data = _msg(BGR, pad=10)
    out = raw_to_array(h, w, "bgr8", step, data)
    assert out.shape == BGR.shape and not (out == 0xEE).all(axis=2).any()


def test_yuv422_becomes_colour():
    uyvy = np.full((4, 8, 2), 128, np.uint8)  # U = V = 128, Y = 128: mid grey
    h, w, step, data = _msg(uyvy)
    out = raw_to_array(h, w, "yuv422", step, data)
    assert out.shape == (4, 8, 3) and np.abs(out.astype(int) - 128).max() <= 2


@pytest.mark.parametrize("args,match", [
    ((2, 2, "32FC1", 8, bytes(16)), "encoding '32FC1' is not supported"),
    ((2, 4, "bgr8", 6, bytes(12)), "step 6 is shorter than a row of 4 bgr8 pixels"),
    ((3, 2, "mono8", 2, bytes(4)), "4 bytes of data for 3 rows of step 2"),
])
def test_bad_raw_images_say_why(args, match):
    with pytest.raises(ImageError, match=match):
        raw_to_array(*args)


def test_compressed_payloads_are_told_by_their_bytes_not_their_format():
    jpg = cv2.imencode(".jpg", BGR)[1].tobytes()
    png = cv2.imencode(".png", BGR)[1].tobytes()
    for fmt in ("jpeg", "bgr8; jpeg compressed bgr8", "rgb8; jpeg compressed bgr8", "", "png"):
        assert compressed_suffix(jpg, fmt) == ".jpg"
    assert compressed_suffix(png, "mono8; png compressed ") == ".png"
    assert compressed_suffix(cv2.imencode(".bmp", BGR)[1].tobytes()) == ".bmp"
    with pytest.raises(ImageError, match="compressedDepth image is a depth map"):
        compressed_suffix(bytes(12) + png, "16UC1; compressedDepth png")
    with pytest.raises(ImageError, match="empty image data"):
        compressed_suffix(b"", "jpeg")
