"""Bags of raw ``sensor_msgs/Image`` frames in each encoding import to lossless PNG frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scara_view.ingest import import_rosbag
from scara_view.session import Session

from ._bagwriter import JOINTS, encode_raw, write_bag

N = 2


def _decoded_demo(demo):
    s = Session(demo)
    return [cv2.imdecode(np.fromfile(s.frames_dir / f, np.uint8), cv2.IMREAD_COLOR)
            for f in s.files[:N]]


def _png(path):
    return cv2.imdecode(np.fromfile(path, np.uint8), cv2.IMREAD_UNCHANGED)


@pytest.mark.parametrize("kind,encoding,pad", [
    ("mcap", "bgr8", 0), ("ros1", "rgb8", 0), ("sqlite3", "rgb8", 8),
    ("mcap", "mono8", 3), ("ros1", "mono16", 0), ("mcap", "mono16_be", 4),
])
def test_raw_frames_are_stored_without_loss(demo, tmp_path, kind, encoding, pad):
    bag = write_bag(demo, tmp_path, kind, frames=N, image=encoding, pad_rows=pad,
                    image_topic="/camera/image_raw")
    res = import_rosbag(bag, tmp_path / "out", joints=",".join(JOINTS), manifest=demo)
    assert res.frame_formats == {".png": N} and res.image_type == "sensor_msgs/msg/Image"
    s = Session(tmp_path / "out")
    for bgr, name in zip(_decoded_demo(demo), s.files, strict=True):
        want, _ = encode_raw(bgr, encoding)
        if encoding == "rgb8":
            want = bgr
        got = _png(s.frames_dir / name)
        np.testing.assert_array_equal(got, want.astype(want.dtype.newbyteorder("=")))
    np.testing.assert_array_equal(s.times, Session(demo).times[:N])
    assert s.camera == Session(demo).camera  # the size check passed against the raw frames


@pytest.mark.parametrize("pattern", ["rggb", "gbrg"])
def test_bayer_frames_are_demosaiced_to_colour(demo, tmp_path, pattern):
    bag = write_bag(demo, tmp_path, "mcap", frames=1, image=f"bayer_{pattern}8",
                    image_topic="/camera/image_raw")
    import_rosbag(bag, tmp_path / "out", joints=",".join(JOINTS), manifest=demo)
    s = Session(tmp_path / "out")
    got = _png(s.frames_dir / s.files[0])
    (orig,) = _decoded_demo(demo)[:1]
    assert got.shape == orig.shape
    # demosaicing interpolates, so compare colour, not pixels: on average within a few levels
    diff = np.abs(got.astype(int) - orig.astype(int)).mean(axis=(0, 1))
    assert diff.max() < 6, diff
    swapped = np.abs(got[..., ::-1].astype(int) - orig.astype(int)).mean(axis=(0, 1))
    assert swapped.max() > 2 * diff.max()  # red and blue the wrong way round would show
