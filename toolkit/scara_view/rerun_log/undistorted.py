"""The undistorted view: each raw frame remapped to a pinhole view, on a worker thread.

`UndistortedView` undistorts and JPEG-encodes a frame on one worker thread
(OpenCV's remap and encode release the GIL, so the main thread goes on with the
next frame) and logs it to ``undistorted/image``; at most one frame waits, so
memory stays bounded. Its size is `undistorted_view_size`: half the raw
frame, at most `UNDISTORTED_MAX_WIDTH` pixels wide, unless asked otherwise;
smaller than half, it is sampled nearest (`view_interpolation`).
Markers are drawn on it through the view's camera matrix `P`
(``uv = P [x, y, 1]`` for normalized image coordinates ``x, y``).
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor

import cv2
import numpy as np
import rerun as rr

from ..geometry.camera import CameraModel
from . import paths
from .images import encoded_image

#: The default undistorted view is at most this many pixels wide: its remap reads the raw frame
#: and its JPEG encode scales with its pixels, a third of a 1920x1440 replay's logging at half size.
UNDISTORTED_MAX_WIDTH = 640


def undistorted_view_size(image_size, scale: float | None = None) -> tuple[int, int]:
    """``(width, height)`` of the logged undistorted frame for raw frames of `image_size`.

    `scale` is its size relative to the raw frame; None (the default) is half
    the raw size, at most `UNDISTORTED_MAX_WIDTH` pixels wide (1920x1440 ->
    640x480, 640x480 -> 320x240).
    """
    w, h = (int(v) for v in image_size)
    if scale is None:
        scale = min(0.5, UNDISTORTED_MAX_WIDTH / w)
    return max(16, int(round(w * scale))), max(16, int(round(h * scale)))


def view_interpolation(image_size, size) -> int:
    """``cv2.remap``'s interpolation for a view of `size` from raw frames of `image_size`.

    Bilinear down to half the raw size, where its 2x2 taps average the four
    pixels a view pixel stands for; nearest below that (a 1920x1440 frame's
    640x480 view), where bilinear no longer averages them either and reads
    twice the raw rows: the view's remap takes about a quarter less CPU, which
    a logged replay at that size needs (docs/performance.md).
    """
    return cv2.INTER_NEAREST if size[0] < 0.5 * image_size[0] else cv2.INTER_LINEAR


def encode_jpeg(image: np.ndarray, quality: int = 85) -> bytes:
    """JPEG bytes of a BGR image (``ValueError`` if OpenCV cannot encode it)."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()


class UndistortedView:
    """Undistort, encode and log frames on a worker thread, one frame in flight.

    Parameters
    ----------
    rec : rerun.RecordingStream
    camera : CameraModel
    size : (int, int)
        ``(width, height)`` of the view (`undistorted_view_size`).
    """

    def __init__(self, rec: rr.RecordingStream, camera: CameraModel, size: tuple[int, int]):
        self.rec = rec
        self.camera = camera
        self.size = tuple(size)
        self.interpolation = view_interpolation(camera.image_size, self.size)
        self._pool: ThreadPoolExecutor | None = None
        self._pending: Future | None = None

    @property
    def P(self) -> np.ndarray:
        """``(3, 3)`` camera matrix of the view."""
        return self.camera.undistort_maps(self.size)[2]

    def to_view(self, uv) -> np.ndarray:
        """Raw pixels ``(N, 2)`` -> the view's pixels."""
        P = self.P
        xy = self.camera.pixel_to_normalized(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
        return xy @ P[:2, :2].T + P[:2, 2]

    def submit(self, index: int, t: float, image: np.ndarray) -> None:
        """Log frame `index` (time `t`) undistorted, once the previous one is done.

        Rerun's time is per thread, so the worker sets the frame's time itself.
        """
        if self._pending is not None:
            self._pending.result()  # at most one frame waits: memory stays bounded
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="scara-view-undistort")
        self._pending = self._pool.submit(self._log, index, t, image)

    def _log(self, index: int, t: float, image: np.ndarray) -> None:
        self.rec.set_time("frame", sequence=index)
        self.rec.set_time("time", duration=float(t))
        try:
            und = self.camera.undistort_image(image, self.size, interpolation=self.interpolation)
            self.rec.log(paths.UNDISTORTED_IMAGE, encoded_image(encode_jpeg(und, 80)))
        except Exception as e:  # a view must not end the replay: say so in the recording
            self.rec.log(paths.EVENTS, rr.TextLog(
                f"frame {index}: undistorted view failed: {type(e).__name__}: {e}", level="ERROR"))

    def close(self) -> None:
        """Wait for the last frame and stop the worker."""
        try:
            if self._pending is not None:
                self._pending.result()
        finally:
            self._pending = None
            if self._pool is not None:
                self._pool.shutdown()
                self._pool = None
