"""Peak memory and time of `scara-view import rosbag` for a short and a long bag.

    python benchmarks/bench_import.py [--session DIR] [--counts 200 2000] [--kinds ros1 mcap]

Each bag holds N CompressedImage frames (the source session's JPEGs, cycled,
2 s apart), JointState at 20 Hz and a CameraInfo per frame, written with
rosbags' own writers (tests/ingest/_bagwriter.py). Each import runs in its
own process and its peak RSS is read from the kernel (``ru_maxrss`` of the
child). Messages stream, so the peaks should be about equal.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_memory import peak_rss_mb
from common import cycled_session

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def with_encoders(session: Path, n_frames: int, hz: float = 20.0) -> Path:
    t = np.arange(-0.25, 2.0 * n_frames + 0.25, 1.0 / hz)
    j1, j2 = np.sin(t / 10.0), 0.5 * np.cos(t / 7.0)
    rows = "\n".join(f"{a:.3f},{b:.17g},{c:.17g}" for a, b, c in zip(t, j1, j2, strict=True))
    (session / "encoders.csv").write_text("t,joint1,joint2\n" + rows + "\n")
    return session


def main():
    from ingest._bagwriter import JOINTS, write_bag

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, default=ROOT / "sessions" / "demo",
                    help="source of the frames and the camera (default: sessions/demo)")
    ap.add_argument("--counts", nargs="*", type=int, default=[200, 2000])
    ap.add_argument("--kinds", nargs="*", default=["ros1", "mcap"])
    a = ap.parse_args()
    print("| bag | frames | bag size (MB) | peak RSS (MB) | import time (s) |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for n in a.counts:
            s = with_encoders(cycled_session(a.session, n, d / f"s{n}"), n)
            for kind in a.kinds:
                bag = write_bag(s, d, kind, name=f"b{n}_{kind}")
                size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.iterdir()))
                out = d / f"out{n}_{kind}"
                t0 = time.perf_counter()
                mb = peak_rss_mb([sys.executable, "-m", "scara_view", "import", "rosbag", str(bag),
                                  str(out), "--joints", ",".join(JOINTS), "-q"])
                dt = time.perf_counter() - t0
                print(f"| {kind} | {n} | {size / 1e6:.0f} | {mb:.0f} | {dt:.1f} |", flush=True)
                subprocess.run(["rm", "-rf", str(bag), str(out)], check=True)


if __name__ == "__main__":
    main()
