"""JPEG frames through libjpeg-turbo: OpenCV's pixels, and OpenCV's answer where they could differ."""

from __future__ import annotations

import io
from pathlib import Path

import cv2
import numpy as np
import pytest
import simplejpeg
from PIL import Image

from scara_view.session import frames
from scara_view.session.jpeg import decode_jpeg, exif_orientation

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


def opencv(data: bytes):
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def scene(h: int, w: int, seed: int = 0) -> np.ndarray:
    """Smooth colours with some noise: chroma edges that each upsampling treats its own way."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 256, (h // 8 + 2, w // 8 + 2, 3), dtype=np.uint8)
    img = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
    return cv2.add(img, rng.integers(0, 24, (h, w, 3), dtype=np.uint8))


def encoded(img: np.ndarray, *params: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 85, *params])
    assert ok
    return buf.tobytes()


SAMPLING = {
    "420": cv2.IMWRITE_JPEG_SAMPLING_FACTOR_420,
    "422": cv2.IMWRITE_JPEG_SAMPLING_FACTOR_422,
    "444": cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444,
    "440": cv2.IMWRITE_JPEG_SAMPLING_FACTOR_440,
    "411": cv2.IMWRITE_JPEG_SAMPLING_FACTOR_411,
}


def variants():
    for name, flag in SAMPLING.items():
        for h, w in ((480, 640), (23, 37), (721, 961)):
            yield f"{name}-{w}x{h}", encoded(scene(h, w), cv2.IMWRITE_JPEG_SAMPLING_FACTOR, flag)
    img = scene(240, 320, 1)
    yield "progressive", encoded(img, cv2.IMWRITE_JPEG_PROGRESSIVE, 1)
    yield "optimized", encoded(img, cv2.IMWRITE_JPEG_OPTIMIZE, 1)
    yield "restart-markers", encoded(img, cv2.IMWRITE_JPEG_RST_INTERVAL, 4)
    yield "grey", encoded(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
    yield "cmyk", simplejpeg.encode_jpeg(np.dstack([img, img[..., :1]]).copy(), 90, "CMYK")


@pytest.mark.parametrize("name, data", list(variants()), ids=lambda v: v if isinstance(v, str) else "")
def test_same_pixels_as_opencv(name, data):
    got = decode_jpeg(data)
    assert got is not None, f"{name}: the fast decoder declined"
    want = opencv(data)
    assert got.dtype == np.uint8 and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_same_pixels_as_opencv_on_the_demo_session():
    files = sorted((DEMO / "frames").glob("*.jpg"))
    assert files
    for f in files[::5]:
        data = f.read_bytes()
        got = decode_jpeg(data)
        assert got is not None
        np.testing.assert_array_equal(got, opencv(data))


def with_exif(img: np.ndarray, orientation: int | None) -> bytes:
    exif = Image.Exif()
    if orientation is not None:
        exif[0x0112] = orientation
    exif[0x010F] = "scara-view test"  # a maker, so that the segment is there without an orientation
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img[..., ::-1])).save(out, "JPEG", quality=90,
                                                                exif=exif.tobytes())
    return out.getvalue()


def test_an_exif_orientation_is_left_to_opencv_which_applies_it():
    img = scene(40, 64)
    data = with_exif(img, 6)  # rotate 90 degrees clockwise to view
    assert exif_orientation(data) == 6
    assert decode_jpeg(data) is None
    got, err = frames.decode(data, "rotated.jpg")
    assert err is None and got.shape[:2] == (64, 40)  # OpenCV turned it
    np.testing.assert_array_equal(got, opencv(data))


@pytest.mark.parametrize("orientation", [1, None])
def test_exif_without_a_turn_takes_the_fast_decoder(orientation):
    data = with_exif(scene(40, 64), orientation)
    assert exif_orientation(data) == 1
    got = decode_jpeg(data)
    assert got is not None
    np.testing.assert_array_equal(got, opencv(data))


def test_a_garbled_exif_segment_gives_opencvs_pixels():
    img = scene(32, 48)
    data = encoded(img)
    # An APP1 "Exif" segment whose TIFF header is garbage, right after SOI: neither decoder
    # reads an orientation from it.
    body = b"Exif\x00\x00" + b"\x13\x37" * 8
    garbled = data[:2] + b"\xff\xe1" + (len(body) + 2).to_bytes(2, "big") + body + data[2:]
    got, err = frames.decode(garbled, "x.jpg")
    assert err is None
    np.testing.assert_array_equal(got, opencv(garbled))
    np.testing.assert_array_equal(got, opencv(data))


def test_exif_that_cannot_be_read_is_left_to_opencv():
    assert exif_orientation(b"\xff\xd8\xff\xe1\x00\x10Exif\x00\x00garbage") is None
    assert decode_jpeg(b"\xff\xd8\xff\xe1\x00\x10Exif\x00\x00garbage") is None


def test_damaged_bytes_get_opencvs_answer():
    data = encoded(scene(120, 160))
    truncated = data[: len(data) * 2 // 3]
    assert decode_jpeg(truncated) is None
    assert opencv(truncated) is None
    img, err = frames.decode(truncated, "cut.jpg")
    assert img is None and "cut.jpg: cannot be decoded" in err

    corrupt = bytearray(data)
    corrupt[len(data) // 2: len(data) // 2 + 40] = bytes(40)
    corrupt = bytes(corrupt)
    assert decode_jpeg(corrupt) is None  # libjpeg-turbo warns, so it declines
    want = opencv(corrupt)
    img, err = frames.decode(corrupt, "corrupt.jpg")
    assert (img is None) == (want is None)
    if want is not None:  # OpenCV decodes what it can, as before
        np.testing.assert_array_equal(img, want)

    assert decode_jpeg(b"\xff\xd8\xff" + bytes(range(256)) * 4) is None


def test_frames_take_the_fast_decoder(monkeypatch):
    """A JPEG frame is decoded without cv2.imdecode, a PNG one with it."""
    img = scene(48, 64)
    calls = []
    real = cv2.imdecode
    monkeypatch.setattr(cv2, "imdecode", lambda *a: calls.append(1) or real(*a))
    got, err = frames.decode(encoded(img), "a.jpg")
    assert err is None and got is not None and calls == []
    ok, png = cv2.imencode(".png", img)
    got, err = frames.decode(png.tobytes(), "a.png")
    assert err is None and calls == [1]
    np.testing.assert_array_equal(got, img)


def test_an_exif_segment_after_other_segments_is_found():
    """The header walk looks past APPn segments before Exif, as OpenCV's reader does."""
    data = with_exif(scene(40, 64), 6)
    at = data.index(b"\xff\xe1")  # Pillow writes APP0 (JFIF) then APP1 (Exif)
    icc = b"ICC_PROFILE\x00" + bytes(3000)
    app2 = b"\xff\xe2" + (len(icc) + 2).to_bytes(2, "big") + icc
    moved = data[:at] + app2 + data[at:]
    assert exif_orientation(moved) == 6 and decode_jpeg(moved) is None
    got, err = frames.decode(moved, "moved.jpg")
    assert err is None and got.shape[:2] == (64, 40)
    np.testing.assert_array_equal(got, opencv(moved))
