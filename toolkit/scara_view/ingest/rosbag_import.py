"""`import_rosbag`: a ROS bag -> a session folder, streamed and written atomically.

What goes where::

    image topic (Image | CompressedImage)  -> frames/frame_NNNNNN.<jpg|png|...>, frames.csv
    joint topic (JointState), two joints   -> encoders.csv   t,joint1,joint2 (radians)
    camera info topic (CameraInfo), first  -> calibration/camera.yaml
    --manifest (or the contract's example) -> session.toml

Times are ``header.stamp`` of each message, in seconds after the first
frame's stamp; a topic whose first stamp is zero (a driver that never sets
it) uses the bag's receive time instead, and the import says so. Frames and
encoder samples whose time does not increase, and joint messages that lack
one of the two joints, are skipped and counted in the report: nothing is
dropped without a line saying so.

Messages are read one at a time in the bag's order and written at once;
encoder samples go to a scratch file in absolute time and are rewritten
relative to the first frame at the end, so memory does not grow with the
bag. Everything is written into a hidden folder beside ``OUT`` that takes
the name ``OUT`` only when the session is complete and has been read back.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..geometry.camera import CameraModel
from ..session.calibration_files import write_camera
from ..session.errors import SessionError
from ..session.inspection import inspect_session
from ..session.session import Session
from ..session.writing import EncoderWriter, FrameWriter, check_target, staged_folder
from .bagfile import CAMERA_INFO, COMPRESSED_IMAGE, IMAGE, JOINT_STATE, Bag, open_bag, pick_topic
from .camera_info import CameraInfoError, from_message, to_camera
from .images import ImageError, compressed_suffix, decoded_size, raw_to_png
from .manifest import check_user_manifest, manifest_text, stated_camera_model

#: Seconds read before and after a --start/--duration window, for the encoder
#: samples that bracket the first and last frames.
PAD_S = 5.0
_SCRATCH = ".encoders-ns.csv"


@dataclass
class Skipped:
    """Messages of one kind that were skipped: how many, and the first one's reason."""

    what: str
    count: int = 0
    first: str = ""

    def add(self, reason: str) -> None:
        self.count += 1
        self.first = self.first or reason

    def line(self) -> str:
        return f"{self.count} {self.what} skipped, first: {self.first}"


@dataclass
class RosbagImport:
    """What `import_rosbag` did.

    Attributes
    ----------
    out : Path
    bag : Path
    kind : str
        The bag's kind (``"ROS 1 bag"``, ``"ROS 2 bag (mcap)"``, ...).
    image_topic, image_type : str
    joint_topic : str or None
    joints : (str, str) or None
    camera_info_topic : str or None
    frames, encoder_samples : int
        Written.
    frame_formats : dict
        Suffix -> count (``{".jpg": 40}``).
    duration_s : float
        First to last frame.
    camera : CameraModel or None
    notes : list of str
        How things were chosen and read.
    warnings : list of str
        What was skipped or looks wrong.
    problems : list of str
        What ``scara-view info`` finds in the written session.
    """

    out: Path
    bag: Path
    kind: str = ""
    image_topic: str = ""
    image_type: str = ""
    joint_topic: str | None = None
    joints: tuple[str, str] | None = None
    camera_info_topic: str | None = None
    frames: int = 0
    encoder_samples: int = 0
    frame_formats: dict[str, int] = field(default_factory=dict)
    duration_s: float = 0.0
    camera: CameraModel | None = None
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def _stamp_ns(msg) -> int:
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


class _Clock:
    """The time of a topic's messages: header stamps, or receive times for a topic never stamped.

    `decide` looks at the topic's first few messages before the import: when
    all their stamps are zero the driver does not stamp, and the bag's receive
    times are used. Otherwise stamps are used; a zero stamp then is taken as
    the clock's own zero for the first message (a clock that starts at 0), and
    skipped and counted anywhere else.
    """

    LOOK = 3  # messages looked at

    def __init__(self, topic: str, role: str, notes: list[str]):
        self.topic, self.role, self.notes = topic, role, notes
        self.source = "header"
        self.offset_ns: int | None = None  # stamp - receive time of the first stamped message
        self.seen = 0
        self.zero = Skipped(f"{role} messages with a zero header.stamp")
        self.bag_start_ns = 0

    def decide(self, bag: Bag, topic) -> None:
        self.bag_start_ns = bag.start_ns
        stamps = []
        for conn, log_ns, raw in bag.reader.messages(connections=topic.connections):
            stamps.append(_stamp_ns(bag.deserialize(raw, conn.msgtype, topic.name, log_ns)))
            if len(stamps) == self.LOOK:
                break
        if stamps and not any(stamps):
            self.source = "receive"
            self.notes.append(f"{self.topic}: header.stamp is zero, so {self.role} times are the "
                              "bag's receive times")

    def time(self, stamp_ns: int, log_ns: int) -> int | None:
        first = self.seen == 0
        self.seen += 1
        if self.source == "receive":
            return log_ns
        if stamp_ns == 0 and not first:
            self.zero.add(f"at {(log_ns - self.bag_start_ns) / 1e9:.3f} s of the bag")
            return None
        if self.offset_ns is None and stamp_ns:
            self.offset_ns = stamp_ns - log_ns
        return stamp_ns


def _joint_names(joints) -> tuple[str, str] | None:
    if joints is None:
        return None
    if isinstance(joints, str):
        joints = [j.strip() for j in joints.split(",")]
    joints = tuple(j for j in joints if j)
    if len(joints) != 2 or joints[0] == joints[1]:
        raise SessionError("--joints", f"needs two different joint names, NAME1,NAME2; got {joints!r}")
    return joints


def _window(bag: Bag, start, duration) -> tuple[int, int]:
    length = (bag.end_ns - bag.start_ns) / 1e9
    t0 = bag.start_ns + round((start or 0.0) * 1e9)
    if start is not None and start < 0:
        raise SessionError("--start", f"must be 0 or more seconds, got {start:g}")
    if duration is not None and duration <= 0:
        raise SessionError("--duration", f"must be more than 0 seconds, got {duration:g}")
    if start and t0 >= bag.end_ns:
        raise SessionError(bag.path, f"--start {start:g} s is past the end of the bag "
                           f"(it lasts {length:.3f} s)")
    t1 = t0 + round(duration * 1e9) if duration is not None else bag.end_ns + 1
    return t0, t1


def _describe(result: RosbagImport, bag: Bag, start, duration, manifest: Path | None) -> str:
    parts = [f"imported by scara-view import rosbag from {bag.path.resolve()} ({bag.kind})",
             f"frames: {result.image_topic} ({result.image_type.rsplit('/', 1)[-1]})"]
    if result.joint_topic:
        parts.append(f"joints {result.joints[0]},{result.joints[1]} of {result.joint_topic}")
    if result.camera_info_topic and result.camera is not None:
        parts.append(f"camera from {result.camera_info_topic}")
    if start or duration is not None:
        end = f"{(start or 0) + duration:g}" if duration is not None else "end"
        parts.append(f"bag time {start or 0:g} s to {end}")
    parts.append(f"manifest from {manifest.resolve()}" if manifest else
                 "manifest: the contract's example values (edit them)")
    return "; ".join(parts)


def import_rosbag(bag, out, *, image_topic: str | None = None, joint_topic: str | None = None,
                  joints=None, camera_info_topic: str | None = None, manifest=None,
                  start: float | None = None, duration: float | None = None, force: bool = False,
                  progress: Callable[[Iterable, int], Iterable] | None = None) -> RosbagImport:
    """Write a session folder from a ROS 1 bag, a ROS 2 bag or an MCAP file.

    Parameters
    ----------
    bag : str or Path
        A ROS 1 ``.bag``, a ROS 2 bag folder (sqlite3 or MCAP storage), or a
        bare ``.mcap`` / ``.db3`` file.
    out : str or Path
        The session folder to write.
    image_topic, joint_topic, camera_info_topic : str, optional
        Topics. Without one, the bag's only topic of the type is used; with
        none of the type, encoders or camera are left out (images are required).
    joints : str or (str, str), optional
        ``"NAME1,NAME2"``: the JointState names of joint 1 and joint 2.
        Needed unless the JointState messages name exactly two joints.
    manifest : str or Path, optional
        A ``session.toml`` (or a session folder) for the rig.
    start, duration : float, optional
        Seconds of the bag to import, from the bag's first message.
    force : bool
        Replace an existing session folder `out`.
    progress : callable, optional
        ``progress(messages, length) -> messages``, wrapped around the loop.

    Returns
    -------
    RosbagImport

    Raises
    ------
    SessionError
        One line naming the bag (or the option) for every reason the bag
        cannot become a session: unknown format, a topic that is not there
        (the topics that are are listed), a type that does not fit, no frame,
        a camera for another image size, `out` existing without `force`.
    """
    out = Path(out)
    bag_path = Path(bag)
    check_target(out, force=force)
    pair = _joint_names(joints)
    user_manifest = check_user_manifest(manifest) if manifest is not None else None
    result = RosbagImport(out=out, bag=bag_path)
    with open_bag(bag_path) as b:
        result.kind = b.kind
        if b.note:
            result.notes.append(b.note)
        img, note = pick_topic(b, image_topic, (IMAGE, COMPRESSED_IMAGE), "--image-topic",
                               required=True)
        result.notes += [note] if note else []
        jt, note = pick_topic(b, joint_topic, (JOINT_STATE,), "--joint-topic", required=False)
        result.notes += [note] if note else []
        ci, note = pick_topic(b, camera_info_topic, (CAMERA_INFO,), "--camera-info-topic",
                              required=False)
        result.notes += [note] if note else []
        if jt is not None and jt.count == 0:
            if pair is not None:
                raise SessionError(b.path, f"--joint-topic {jt.name} has no messages")
            result.warnings.append(f"{jt.name} has no messages")
            jt = None
        if pair is not None and jt is None:
            raise SessionError(b.path, f"--joints {','.join(pair)} given but the bag has no "
                               f"JointState topic; it has {b.listing()}")
        if jt is None:
            result.warnings.append("no JointState messages: no encoders.csv (no errors against "
                                   "the encoders in replay and report)")
        if ci is None:
            result.notes.append("no CameraInfo messages: no calibration/camera.yaml (calibrate, or "
                                "scara-view import camera-info ost.yaml OUT)")
        result.image_topic, result.image_type = img.name, img.msgtype
        result.joint_topic = jt.name if jt else None
        result.camera_info_topic = ci.name if ci else None
        explicit_model = None
        if user_manifest is not None:
            explicit_model = stated_camera_model(_raw_toml(user_manifest))
        if ci is not None:
            result.camera = _first_camera(b, ci, explicit_model, result)
        with staged_folder(out, force=force) as tmp:
            t0_ns = _stream(b, tmp, img, jt, ci, pair, start, duration, result, progress)
            if result.camera is not None:
                write_camera(tmp / "calibration" / "camera.yaml", result.camera,
                             {"imported_from": f"{ci.name} of {bag_path.name}"})
            text, notes = manifest_text(
                name=out.name, description=_describe(result, b, start, duration, user_manifest),
                user_manifest=user_manifest,
                camera_model=result.camera.model if result.camera is not None else None)
            result.notes += notes
            (tmp / "session.toml").write_text(text, encoding="utf-8")
            _check_written(tmp, result)
            if result.joint_topic is not None:
                _write_encoders(tmp, t0_ns, result)
    return result


def _raw_toml(path: Path) -> dict:
    import tomllib

    return tomllib.loads(path.read_text(encoding="utf-8-sig"))


def _first_camera(b: Bag, ci, explicit_model, result: RosbagImport) -> CameraModel | None:
    for conn, log_ns, raw in b.reader.messages(connections=ci.connections):
        msg = b.deserialize(raw, conn.msgtype, ci.name, log_ns)
        try:
            camera, notes = to_camera(from_message(msg), explicit_model)
        except CameraInfoError as e:
            result.warnings.append(f"{ci.name}: {e}; no calibration/camera.yaml written")
            return None
        result.notes += [f"{ci.name}: {n}" for n in notes]
        return camera
    result.warnings.append(f"{ci.name}: no message; no calibration/camera.yaml written")
    return None


def _stream(b: Bag, tmp: Path, img, jt, ci, pair, start, duration, result: RosbagImport,
            progress) -> int:
    """Read the bag once: frames and frames.csv, encoder samples to the scratch file.

    Returns the first frame's time (ns), the zero of every time in the session.
    """
    t_start, t_stop = _window(b, start, duration)
    windowed = bool(start) or duration is not None
    lo = t_start - round(PAD_S * 1e9) if windowed else None
    hi = t_stop + round(PAD_S * 1e9) if windowed else None
    conns = list(img.connections) + (list(jt.connections) if jt else []) + \
        (list(ci.connections) if ci else [])
    total = img.count + (jt.count if jt else 0) + (ci.count if ci else 0)
    if windowed:
        span = max(1, b.end_ns - b.start_ns)
        total = max(1, round(total * min(1.0, (min(hi, b.end_ns) - max(lo, b.start_ns)) / span)))
    messages = b.reader.messages(connections=conns, start=lo, stop=hi)
    if progress is not None:
        messages = progress(messages, total)

    frame_clock = _Clock(img.name, "frame", result.notes)
    frame_clock.decide(b, img)
    joint_clock = _Clock(jt.name, "joint", result.notes) if jt else None
    if joint_clock is not None:
        joint_clock.decide(b, jt)
    skipped_frames = Skipped("frames whose time is not after the previous frame's")
    bad_images = Skipped("image messages that are not images")
    missing = Skipped("JointState messages without both joints")
    late_joints = Skipped("JointState samples whose time is not after the previous one's")
    changed_info = Skipped("CameraInfo messages that differ from the first (the first is used)")
    first_info = None
    t0_ns = last_frame_ns = None
    last_joint_ns = None
    before = None  # the last joint sample before the window: (t_ns, j1, j2)
    after_written = False
    names_seen: set[str] = set()
    jt_msgs = 0
    scratch = open(tmp / _SCRATCH, "w", encoding="utf-8")
    frames = FrameWriter(tmp)
    try:
        for conn, log_ns, raw in messages:
            topic = conn.topic
            if topic == img.name:
                if not t_start <= log_ns < t_stop:
                    continue
                msg = b.deserialize(raw, conn.msgtype, topic, log_ns)
                t_ns = frame_clock.time(_stamp_ns(msg), log_ns)
                if t_ns is None:
                    continue
                if last_frame_ns is not None and t_ns <= last_frame_ns:
                    skipped_frames.add(f"t={(t_ns - t0_ns) / 1e9:.6f} s after "
                                       f"t={(last_frame_ns - t0_ns) / 1e9:.6f} s")
                    continue
                try:
                    data, suffix, size = _frame_bytes(msg, conn.msgtype)
                except ImageError as e:
                    if frames.count == 0 and bad_images.count == 0 and conn.msgtype == IMAGE:
                        raise SessionError(b.path, f"{topic}: {e}") from None
                    bad_images.add(f"at {(log_ns - b.start_ns) / 1e9:.3f} s: {e}")
                    continue
                if frames.count == 0:
                    _check_size(b, img.name, size, data, result)
                if t0_ns is None:
                    t0_ns = t_ns
                frames.add(data, suffix, (t_ns - t0_ns) / 1e9)
                result.frame_formats[suffix] = result.frame_formats.get(suffix, 0) + 1
                last_frame_ns = t_ns
            elif jt is not None and topic == jt.name:
                msg = b.deserialize(raw, conn.msgtype, topic, log_ns)
                jt_msgs += 1
                names = [str(n) for n in msg.name]
                names_seen.update(names)
                if pair is None:
                    pair = _default_pair(b, jt.name, names, result)
                sample = _joint_sample(msg, names, pair, missing, log_ns - b.start_ns)
                if sample is None:
                    continue
                t_ns = joint_clock.time(_stamp_ns(msg), log_ns)
                if t_ns is None:
                    continue
                row = (t_ns,) + sample
                if log_ns < t_start:
                    before = row
                    continue
                if log_ns >= t_stop:
                    if after_written:
                        continue
                    after_written = True
                for r in ((before, row) if before is not None else (row,)):
                    if last_joint_ns is not None and r[0] <= last_joint_ns:
                        late_joints.add(f"{r[0] / 1e9:.6f} s after {last_joint_ns / 1e9:.6f} s")
                        continue
                    scratch.write(f"{r[0]},{r[1]!r},{r[2]!r}\n")
                    last_joint_ns = r[0]
                    result.encoder_samples += 1
                before = None
            elif ci is not None and topic == ci.name:
                if not t_start <= log_ns < t_stop:
                    continue
                msg = b.deserialize(raw, conn.msgtype, topic, log_ns)
                info = from_message(msg)
                key = (info.width, info.height, info.distortion_model, info.K.tobytes(),
                       info.D.tobytes())
                if first_info is None:
                    first_info = key
                elif key != first_info:
                    changed_info.add(f"at {(log_ns - b.start_ns) / 1e9:.3f} s")
    finally:
        frames.close()
        scratch.close()

    result.joints = tuple(pair) if pair else None
    for s in (skipped_frames, bad_images, frame_clock.zero, missing, late_joints, changed_info) + (
            (joint_clock.zero,) if joint_clock else ()):
        if s.count:
            result.warnings.append(s.line())
    if frames.count == 0:
        where = f" between {start or 0:g} s and {(start or 0) + duration:g} s" if duration else (
            f" after {start:g} s" if start else "")
        why = "; ".join(s.line() for s in (skipped_frames, bad_images, frame_clock.zero) if s.count)
        raise SessionError(b.path, f"{img.name}: no frame to import{where} ({img.count} messages "
                           f"in the bag{'; ' + why if why else ''})")
    result.frames = frames.count
    result.duration_s = (last_frame_ns - t0_ns) / 1e9
    if jt is not None:
        if result.encoder_samples == 0:
            seen = ", ".join(sorted(names_seen)) or "none"
            raise SessionError(b.path, f"--joints {','.join(pair or ('?', '?'))}: no JointState "
                               f"message of {jt.name} has both ({jt_msgs} messages; joints "
                               f"named: {seen})")
        _compare_clocks(frame_clock, joint_clock, result)
    else:
        (tmp / _SCRATCH).unlink(missing_ok=True)
    return t0_ns


def _frame_bytes(msg, msgtype: str) -> tuple[bytes, str, tuple[int, int] | None]:
    if msgtype == COMPRESSED_IMAGE:
        data = bytes(memoryview(msg.data))
        return data, compressed_suffix(data, str(msg.format)), None
    png = raw_to_png(int(msg.height), int(msg.width), str(msg.encoding), int(msg.step),
                     msg.data, bool(msg.is_bigendian))
    return png, ".png", (int(msg.width), int(msg.height))


def _check_size(b: Bag, topic: str, size, data: bytes, result: RosbagImport) -> None:
    if size is None:
        size = decoded_size(data)
        if size is None:
            result.warnings.append(f"{topic}: the first frame does not decode; its size is unknown")
            return
    cam = result.camera
    if cam is not None and tuple(cam.image_size) != tuple(size):
        raise SessionError(b.path, f"{result.camera_info_topic}: the CameraInfo is for "
                           f"{cam.width}x{cam.height} images but the frames of {topic} are "
                           f"{size[0]}x{size[1]}; import without it (--camera-info-topic of "
                           "another camera) or calibrate")


def _default_pair(b: Bag, topic: str, names: list[str], result: RosbagImport) -> tuple[str, str]:
    if len(names) == 2:
        result.notes.append(f"--joints not given: joint1 = {names[0]}, joint2 = {names[1]}, "
                            f"the two joints of {topic}")
        return names[0], names[1]
    raise SessionError(b.path, f"--joints NAME1,NAME2 is needed: {topic} names "
                       f"{len(names)} joints ({', '.join(names) or 'none'})")


def _joint_sample(msg, names, pair, missing: Skipped, at_ns: int):
    pos = np.asarray(msg.position, dtype=np.float64).ravel()
    out = []
    for j in pair:
        if j not in names:
            missing.add(f"at {at_ns / 1e9:.3f} s, no joint {j!r} (it has "
                        f"{', '.join(names) or 'none'})")
            return None
        k = names.index(j)
        if k >= pos.size or not math.isfinite(pos[k]):
            missing.add(f"at {at_ns / 1e9:.3f} s, no position for {j!r}")
            return None
        out.append(float(pos[k]))
    return tuple(out)


def _write_encoders(tmp: Path, t0_ns: int, result: RosbagImport) -> None:
    """encoders.csv from the scratch file, relative to the first frame; then its coverage of the frames.

    Both files are streamed line by line (a long bag has many joint samples), so
    the encoders are checked here rather than by reading them back whole.
    """
    scratch = tmp / _SCRATCH
    lo = None
    with open(scratch, encoding="utf-8") as src, EncoderWriter(tmp) as enc:
        for line in src:
            t_ns, j1, j2 = line.rstrip("\n").split(",")
            enc.add((int(t_ns) - t0_ns) / 1e9, float(j1), float(j2))
            lo = enc.last_t if lo is None else lo
        hi = enc.last_t
    scratch.unlink()
    outside = []
    with open(tmp / "frames.csv", encoding="utf-8") as f:
        next(f)
        for line in f:
            name, t = line.rstrip("\n").split(",")
            if not lo <= float(t) <= hi:
                outside.append((name, float(t)))
    if outside:
        name, t = outside[0]
        result.warnings.append(
            f"encoders.csv: samples span {lo:.3f} .. {hi:.3f} s and do not cover {len(outside)} of "
            f"{result.frames} frames ({name} at t={t:.3f} s first); they are not extrapolated")


def _compare_clocks(frames: _Clock, joints: _Clock, result: RosbagImport) -> None:
    if frames.source != joints.source:
        result.warnings.append(f"frame times are {frames.source} times and joint times "
                               f"{joints.source} times: they may be apart by the transport delay")
        return
    if frames.offset_ns is None or joints.offset_ns is None:
        return
    gap = abs(frames.offset_ns - joints.offset_ns) / 1e9
    if frames.source == "header" and gap > 1.0:
        result.warnings.append(
            f"the stamps of {frames.topic} and {joints.topic} seem to be on different clocks: "
            f"stamp minus receive time is {frames.offset_ns / 1e9:+.3f} s for the frames and "
            f"{joints.offset_ns / 1e9:+.3f} s for the joints, so encoders may not line up")


def _check_written(tmp: Path, result: RosbagImport) -> None:
    """Read the new session back as every command will; keep what `info` would call problems.

    Runs before encoders.csv is written (see `_write_encoders`).
    """
    s = Session(tmp)
    report = inspect_session(s, decode=False)
    result.problems = [p.replace(str(tmp), str(result.out)) for p in report.problems]
