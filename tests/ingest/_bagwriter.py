"""Real ROS bags written from a session with rosbags' own writers, for the import tests.

`write_bag` turns (part of) a session into a ROS 1 bag, a ROS 2 sqlite3 bag
or a ROS 2 MCAP bag, the way a rig's recorder would: frames as
``CompressedImage`` (the JPEG bytes as they are) or raw ``Image`` in a chosen
encoding, encoder angles as ``JointState`` (with an extra joint and in an
order of the writer's choosing), the camera as ``CameraInfo``, stamps on an
epoch clock, and messages of a topic nobody asked for.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from scara_view.ingest.camera_info import from_camera
from scara_view.session import Session

KINDS = ("ros1", "sqlite3", "mcap")
BASE_NS = 1_700_000_000_123_456_789  # an epoch clock, not starting at zero
JOINTS = ("scara_joint_1", "scara_joint_2")
ENCODER_TAIL_S = 0.5  # with `frames`, encoder samples up to this long after the last frame


def typestore(kind: str):
    return get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)


class BagOut:
    """One writer behind one interface: ``add(topic, msgtype)``, ``write(conn, ns, msg)``."""

    def __init__(self, path: Path, kind: str, compress: str | None = None):
        self.kind = kind
        self.ts = typestore(kind)
        if kind == "ros1":
            self.w = Writer1(path)
            if compress:  # "lz4" or "bz2" chunks
                self.w.set_compression(getattr(Writer1.CompressionFormat, compress.upper()))
        else:
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self.w = Writer2(path, version=9, storage_plugin=plugin)
            if compress:  # "file" or "message" zstd compression (ros2 bag record --compression-mode)
                self.w.set_compression(getattr(CompressionMode, compress.upper()),
                                       CompressionFormat.ZSTD)
        self.w.open()

    def add(self, topic: str, msgtype: str):
        return self.w.add_connection(topic, msgtype, typestore=self.ts)

    def write(self, conn, log_ns: int, msg) -> None:
        ser = self.ts.serialize_ros1 if self.kind == "ros1" else self.ts.serialize_cdr
        self.w.write(conn, log_ns, ser(msg, conn.msgtype))

    def close(self) -> None:
        self.w.close()

    # message builders (ROS 1 and ROS 2 differ in Header and CameraInfo field names)
    def header(self, ns: int, frame_id: str = "camera"):
        T = self.ts.types["builtin_interfaces/msg/Time"]
        H = self.ts.types["std_msgs/msg/Header"]
        stamp = T(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if self.kind == "ros1":
            return H(seq=0, stamp=stamp, frame_id=frame_id)
        return H(stamp=stamp, frame_id=frame_id)

    def compressed(self, ns, data: bytes, fmt: str = "jpeg"):
        return self.ts.types["sensor_msgs/msg/CompressedImage"](
            header=self.header(ns), format=fmt, data=np.frombuffer(data, np.uint8))

    def image(self, ns, height, width, encoding, step, data: bytes, bigendian=False):
        return self.ts.types["sensor_msgs/msg/Image"](
            header=self.header(ns), height=height, width=width, encoding=encoding,
            is_bigendian=int(bigendian), step=step, data=np.frombuffer(data, np.uint8))

    def joint_state(self, ns, names, positions):
        return self.ts.types["sensor_msgs/msg/JointState"](
            header=self.header(ns, "base"), name=list(names),
            position=np.asarray(positions, dtype=np.float64),
            velocity=np.zeros(0), effort=np.zeros(0))

    def camera_info(self, ns, info):
        ts = self.ts
        roi = ts.types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        P = info.P if info.P is not None else np.hstack([info.K, np.zeros((3, 1))])
        mats = {"d": np.asarray(info.D, np.float64), "k": info.K.ravel().astype(np.float64),
                "r": info.R.ravel().astype(np.float64), "p": P.ravel().astype(np.float64)}
        if self.kind == "ros1":
            mats = {k.upper(): v for k, v in mats.items()}
        return ts.types["sensor_msgs/msg/CameraInfo"](
            header=self.header(ns), height=info.height, width=info.width,
            distortion_model=info.distortion_model, binning_x=0, binning_y=0, roi=roi, **mats)

    def string(self, text: str):
        return self.ts.types["std_msgs/msg/String"](data=text)


def bag_path(root: Path, kind: str, name: str = "run") -> Path:
    """Where `write_bag` puts a bag of a kind: ``run.bag`` or a ``run/`` folder."""
    return root / (f"{name}.bag" if kind == "ros1" else name)


def write_bag(session, root: Path, kind: str, *, frames=None, image: str = "compressed",
              joints=JOINTS, base_ns: int = BASE_NS, camera_info: bool = True,
              image_topic: str = "/camera/image_raw/compressed", name: str = "run",
              compressed_format: str = "jpeg", pad_rows: int = 0, compress: str | None = None
              ) -> Path:
    """Write a bag of `session` and return its path.

    Parameters
    ----------
    session : Session or path
    root : Path
        Folder for the bag.
    kind : {'ros1', 'sqlite3', 'mcap'}
    frames : int, optional
        How many frames (from the first), and the encoder samples up to
        `ENCODER_TAIL_S` after the last of them; default all of both.
    image : str
        ``"compressed"`` (the files' bytes) or a raw encoding (``"rgb8"``,
        ``"bayer_rggb8"``, ``"mono16"``, ...), made from the decoded frames.
    joints : (str, str)
        JointState names of joint 1 and joint 2; the messages also carry a
        third joint, listed first.
    base_ns : int
        Header stamp of t = 0 of the session.
    camera_info : bool
        Write the session's camera.yaml as CameraInfo on ``/camera/camera_info``.
    pad_rows : int
        Extra bytes at the end of each raw image row (``step > width * bpp``).
    compress : str, optional
        ROS 1: ``"lz4"`` or ``"bz2"`` chunks; ROS 2: ``"file"`` or ``"message"`` (zstd).
    """
    s = session if isinstance(session, Session) else Session(session)
    path = bag_path(Path(root), kind, name)
    out = BagOut(path, kind, compress)
    img_type = "sensor_msgs/msg/CompressedImage" if image == "compressed" else "sensor_msgs/msg/Image"
    c_img = out.add(image_topic, img_type)
    c_js = out.add("/joint_states", "sensor_msgs/msg/JointState")
    c_ci = out.add("/camera/camera_info", "sensor_msgs/msg/CameraInfo") if camera_info else None
    c_log = out.add("/rosout_text", "std_msgs/msg/String")
    n = len(s) if frames is None else frames
    t_frames = s.times[:n]
    info = from_camera(s.camera, "scara_cam") if camera_info else None
    events = []  # (t seconds, order, kind, payload)
    for i in range(n):
        events.append((float(t_frames[i]), 1, "frame", i))
        if c_ci is not None:
            events.append((float(t_frames[i]), 0, "info", None))
    enc = s.encoders
    if enc is not None:
        keep = enc.t <= t_frames[-1] + ENCODER_TAIL_S if frames is not None else enc.t == enc.t
        for t, (a, b) in zip(enc.t[keep], enc.joints[keep], strict=True):
            events.append((float(t), 2, "joint", (a, b)))
    events.append((float(t_frames[0]) + 0.001, 3, "noise", None))
    events.sort(key=lambda e: (e[0], e[1]))
    files = s.files
    try:
        for t, _, what, payload in events:
            ns = base_ns + round(t * 1e9)
            log_ns = ns + 2_000_000  # received 2 ms after the stamp
            if what == "frame":
                out.write(c_img, log_ns, _image_msg(out, s, files[payload], ns, image,
                                                    compressed_format, pad_rows))
            elif what == "info":
                out.write(c_ci, log_ns - 1000, out.camera_info(ns, info))
            elif what == "joint":
                a, b = payload
                out.write(c_js, log_ns, out.joint_state(ns, ("gripper", joints[1], joints[0]),
                                                        (0.5, b, a)))
            else:
                out.write(c_log, log_ns, out.string("not a camera"))
    finally:
        out.close()
    return path


def _image_msg(out: BagOut, s: Session, file: str, ns: int, image: str, fmt: str, pad: int):
    raw = (s.frames_dir / file).read_bytes()
    if image == "compressed":
        return out.compressed(ns, raw, fmt)
    bgr = cv2.imdecode(np.frombuffer(raw, np.uint8), cv2.IMREAD_COLOR)
    arr, big = encode_raw(bgr, image)
    h, w = arr.shape[:2]
    row = arr.reshape(h, -1).view(np.uint8).reshape(h, -1)
    if pad:
        row = np.hstack([row, np.full((h, pad), 0xAB, np.uint8)])
    return out.image(ns, h, w, image.removesuffix("_be"), row.shape[1], row.tobytes(), big)


def encode_raw(bgr: np.ndarray, encoding: str) -> tuple[np.ndarray, bool]:
    """A BGR uint8 image in a ROS raw encoding: ``(array in the message's layout, bigendian)``."""
    if encoding == "bgr8":
        return bgr, False
    if encoding == "rgb8":
        return bgr[..., ::-1].copy(), False
    if encoding == "mono8":
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), False
    if encoding in ("mono16", "mono16_be"):
        g = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.uint16) * 257
        big = encoding.endswith("_be")
        return g.astype(">u2" if big else "<u2"), big
    if encoding.startswith("bayer_"):
        pattern = encoding[len("bayer_"):-1]  # rggb, bggr, gbrg, grbg
        return mosaic(bgr, pattern), False
    raise ValueError(encoding)


def mosaic(bgr: np.ndarray, pattern: str) -> np.ndarray:
    """A Bayer mosaic as ROS names it: `pattern` is the first two rows, left to right."""
    chan = {"r": 2, "g": 1, "b": 0}
    m = np.zeros(bgr.shape[:2], np.uint8)
    for k, c in enumerate(pattern):
        dy, dx = divmod(k, 2)
        m[dy::2, dx::2] = bgr[dy::2, dx::2, chan[c]]
    return m
