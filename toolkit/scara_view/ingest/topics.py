"""One handler per topic of an import: each message in, session rows out, skips counted.

`import_rosbag` reads the bag once and hands each message to the handler of
its topic:

* `FrameTopic`: ``Image`` / ``CompressedImage`` -> ``frames/`` and ``frames.csv``;
* `JointTopic`: ``JointState`` -> encoder samples, first into a scratch file
  in absolute time (the first frame, the zero of the session's clock, may
  come after the first joint message), then `JointTopic.finish` writes
  ``encoders.csv`` relative to it;
* `InfoTopic`: ``CameraInfo`` after the first -> counted when it differs.

A message that cannot be used is skipped and counted in a `Skipped` with the
first case's reason, never dropped silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..session.errors import SessionError
from ..session.writing import EncoderWriter, FrameWriter
from .bagfile import COMPRESSED_IMAGE, IMAGE, Bag, Topic
from .camera_info import from_message
from .images import ImageError, compressed_suffix, raw_to_png

SCRATCH = ".encoders-ns.csv"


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


def stamp_ns(msg) -> int:
    """``header.stamp`` in nanoseconds (ROS 1 and ROS 2 stamps both read as sec, nanosec)."""
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


class Clock:
    """The time of a topic's messages: header stamps, or receive times for a topic never stamped.

    `decide` looks at the topic's first few messages before the import: when
    all their stamps are zero the driver does not stamp, and the bag's receive
    times are used. Otherwise stamps are used; a zero stamp then is taken as
    the clock's own zero for the first message (a clock that starts at 0), and
    skipped and counted anywhere else.
    """

    LOOK = 3  # messages looked at

    def __init__(self, bag: Bag, topic: Topic, role: str, notes: list[str]):
        self.topic, self.role = topic.name, role
        self.source = "header"
        self.offset_ns: int | None = None  # stamp - receive time of the first stamped message
        self.seen = 0
        self.zero = Skipped(f"{role} messages with a zero header.stamp")
        self.bag_start_ns = bag.start_ns
        stamps = []
        for conn, log_ns, raw in bag.reader.messages(connections=topic.connections):
            stamps.append(stamp_ns(bag.deserialize(raw, conn.msgtype, topic.name, log_ns)))
            if len(stamps) == self.LOOK:
                break
        if stamps and not any(stamps):
            self.source = "receive"
            notes.append(f"{self.topic}: header.stamp is zero, so {role} times are the bag's "
                         "receive times")

    def time(self, stamp: int, log_ns: int) -> int | None:
        """The message's time (ns), or None when it has no stamp (counted in `zero`)."""
        first = self.seen == 0
        self.seen += 1
        if self.source == "receive":
            return log_ns
        if stamp == 0 and not first:
            self.zero.add(f"at {(log_ns - self.bag_start_ns) / 1e9:.3f} s of the bag")
            return None
        if self.offset_ns is None and stamp:
            self.offset_ns = stamp - log_ns
        return stamp


def compare_clocks(frames: Clock, joints: Clock) -> str | None:
    """A warning when frame and joint times may not line up, else None."""
    if frames.source != joints.source:
        return (f"frame times are {frames.source} times and joint times {joints.source} times: "
                "they may be apart by the transport delay")
    if frames.source != "header" or frames.offset_ns is None or joints.offset_ns is None:
        return None
    if abs(frames.offset_ns - joints.offset_ns) > 1_000_000_000:
        return (f"the stamps of {frames.topic} and {joints.topic} seem to be on different clocks: "
                f"stamp minus receive time is {frames.offset_ns / 1e9:+.3f} s for the frames and "
                f"{joints.offset_ns / 1e9:+.3f} s for the joints, so encoders may not line up")
    return None


def frame_bytes(msg, msgtype: str) -> tuple[bytes, str, tuple[int, int] | None]:
    """``(file bytes, suffix, (width, height) or None when not known without decoding)``."""
    if msgtype == COMPRESSED_IMAGE:
        data = bytes(memoryview(msg.data))
        return data, compressed_suffix(data, str(msg.format)), None
    png = raw_to_png(int(msg.height), int(msg.width), str(msg.encoding), int(msg.step),
                     msg.data, bool(msg.is_bigendian))
    return png, ".png", (int(msg.width), int(msg.height))


class FrameTopic:
    """Image messages inside the window -> frame files, in time order.

    Parameters
    ----------
    bag : Bag
    topic : Topic
    root : Path
        The session folder being written.
    window : (int, int)
        Receive times ``[start, stop)`` of the frames to keep, ns.
    first_frame : callable
        Called as ``first_frame(data, size)`` before the first frame is
        written (to check its size against the camera); may raise.
    notes : list of str
    """

    def __init__(self, bag: Bag, topic: Topic, root: Path, window, first_frame, notes):
        self.bag, self.name = bag, topic.name
        self.window = window
        self.first_frame = first_frame
        self.clock = Clock(bag, topic, "frame", notes)
        self.writer = FrameWriter(root)
        self.t0_ns: int | None = None
        self.last_ns: int | None = None
        self.formats: dict[str, int] = {}
        self.late = Skipped("frames whose time is not after the previous frame's")
        self.bad = Skipped("image messages that are not images")

    def take(self, conn, log_ns: int, raw) -> None:
        if not self.window[0] <= log_ns < self.window[1]:
            return
        msg = self.bag.deserialize(raw, conn.msgtype, self.name, log_ns)
        t_ns = self.clock.time(stamp_ns(msg), log_ns)
        if t_ns is None:
            return
        if self.last_ns is not None and t_ns <= self.last_ns:
            self.late.add(f"t={(t_ns - self.t0_ns) / 1e9:.6f} s after "
                          f"t={(self.last_ns - self.t0_ns) / 1e9:.6f} s")
            return
        try:
            data, suffix, size = frame_bytes(msg, conn.msgtype)
        except ImageError as e:
            if self.writer.count == 0 and self.bad.count == 0 and conn.msgtype == IMAGE:
                raise SessionError(self.bag.path, f"{self.name}: {e}") from None  # the encoding
            self.bad.add(f"at {(log_ns - self.bag.start_ns) / 1e9:.3f} s: {e}")
            return
        if self.t0_ns is None:
            self.first_frame(data, size)
            self.t0_ns = t_ns
        self.writer.add(data, suffix, (t_ns - self.t0_ns) / 1e9)
        self.formats[suffix] = self.formats.get(suffix, 0) + 1
        self.last_ns = t_ns

    @property
    def count(self) -> int:
        return self.writer.count

    def skipped(self) -> list[Skipped]:
        return [s for s in (self.late, self.bad, self.clock.zero) if s.count]

    def close(self) -> None:
        self.writer.close()


def joint_sample(msg, names: list[str], pair, missing: Skipped, at_s: float):
    """``(joint1, joint2)`` positions of the named joints, or None (counted in `missing`)."""
    pos = np.asarray(msg.position, dtype=np.float64).ravel()
    out = []
    for j in pair:
        if j not in names:
            missing.add(f"at {at_s:.3f} s, no joint {j!r} (it has {', '.join(names) or 'none'})")
            return None
        k = names.index(j)
        if k >= pos.size or not math.isfinite(pos[k]):
            missing.add(f"at {at_s:.3f} s, no position for {j!r}")
            return None
        out.append(float(pos[k]))
    return tuple(out)


class JointTopic:
    """JointState messages -> encoder samples of two joints, bracketing the window.

    Samples inside the window are kept, and so are the last one before it and
    the first one after it, so that the first and last frames are covered.

    Parameters
    ----------
    bag : Bag
    topic : Topic
    root : Path
    window : (int, int)
    pair : (str, str) or None
        Joint names; None: the two joints of the messages, when they name exactly two.
    notes : list of str
    """

    def __init__(self, bag: Bag, topic: Topic, root: Path, window, pair, notes):
        self.bag, self.name = bag, topic.name
        self.root, self.window, self.pair, self.notes = root, window, pair, notes
        self.clock = Clock(bag, topic, "joint", notes)
        self.scratch = open(root / SCRATCH, "w", encoding="utf-8")
        self.count = 0
        self.messages = 0
        self.names_seen: set[str] = set()
        self.last_ns: int | None = None
        self.before = None  # the last sample before the window: (t_ns, j1, j2)
        self.after_written = False
        self.missing = Skipped("JointState messages without both joints")
        self.late = Skipped("JointState samples whose time is not after the previous one's")

    def _default_pair(self, names: list[str]) -> tuple[str, str]:
        if len(names) == 2:
            self.notes.append(f"--joints not given: joint1 = {names[0]}, joint2 = {names[1]}, the "
                              f"two joints of {self.name}")
            return names[0], names[1]
        raise SessionError(self.bag.path, f"--joints NAME1,NAME2 is needed: {self.name} names "
                           f"{len(names)} joints ({', '.join(names) or 'none'})")

    def take(self, conn, log_ns: int, raw) -> None:
        msg = self.bag.deserialize(raw, conn.msgtype, self.name, log_ns)
        self.messages += 1
        names = [str(n) for n in msg.name]
        self.names_seen.update(names)
        if self.pair is None:
            self.pair = self._default_pair(names)
        sample = joint_sample(msg, names, self.pair, self.missing,
                              (log_ns - self.bag.start_ns) / 1e9)
        if sample is None:
            return
        t_ns = self.clock.time(stamp_ns(msg), log_ns)
        if t_ns is None:
            return
        row = (t_ns,) + sample
        if log_ns < self.window[0]:
            self.before = row
            return
        if log_ns >= self.window[1]:
            if self.after_written:
                return
            self.after_written = True
        for r in (self.before, row) if self.before is not None else (row,):
            if self.last_ns is not None and r[0] <= self.last_ns:
                self.late.add(f"{r[0] / 1e9:.6f} s after {self.last_ns / 1e9:.6f} s")
                continue
            self.scratch.write(f"{r[0]},{r[1]!r},{r[2]!r}\n")
            self.last_ns = r[0]
            self.count += 1
        self.before = None

    def skipped(self) -> list[Skipped]:
        return [s for s in (self.missing, self.late, self.clock.zero) if s.count]

    def close(self) -> None:
        self.scratch.close()

    def finish(self, t0_ns: int, n_frames: int) -> str | None:
        """Write ``encoders.csv`` relative to `t0_ns`; return a warning when it misses frames.

        Both the scratch file and ``frames.csv`` are streamed line by line (a
        long bag has many joint samples), so the encoders are checked here
        rather than by reading them back whole.
        """
        scratch = self.root / SCRATCH
        lo = None
        with open(scratch, encoding="utf-8") as src, EncoderWriter(self.root) as enc:
            for line in src:
                t_ns, j1, j2 = line.rstrip("\n").split(",")
                enc.add((int(t_ns) - t0_ns) / 1e9, float(j1), float(j2))
                lo = enc.last_t if lo is None else lo
            hi = enc.last_t
        scratch.unlink()
        outside = []
        with open(self.root / "frames.csv", encoding="utf-8") as f:
            next(f)
            for line in f:
                name, t = line.rstrip("\n").split(",")
                if not lo <= float(t) <= hi:
                    outside.append((name, float(t)))
        if not outside:
            return None
        name, t = outside[0]
        return (f"encoders.csv: samples span {lo:.3f} .. {hi:.3f} s and do not cover "
                f"{len(outside)} of {n_frames} frames ({name} at t={t:.3f} s first); they are not "
                "extrapolated")


class InfoTopic:
    """CameraInfo messages inside the window: counts those that differ from the first."""

    def __init__(self, bag: Bag, topic: Topic, window):
        self.bag, self.name, self.window = bag, topic.name, window
        self.first = None
        self.changed = Skipped("CameraInfo messages that differ from the first (the first is used)")

    def take(self, conn, log_ns: int, raw) -> None:
        if not self.window[0] <= log_ns < self.window[1]:
            return
        info = from_message(self.bag.deserialize(raw, conn.msgtype, self.name, log_ns))
        key = (info.width, info.height, info.distortion_model, info.K.tobytes(), info.D.tobytes())
        if self.first is None:
            self.first = key
        elif key != self.first:
            self.changed.add(f"at {(log_ns - self.bag.start_ns) / 1e9:.3f} s")

    def skipped(self) -> list[Skipped]:
        return [self.changed] if self.changed.count else []
