"""Peak memory of a replay of 200 vs 2000 frames (default pipeline, default logging to a .rrd).

    python benchmarks/bench_memory.py [--session DIR]

Each replay runs in its own process (`scara-view replay`), and its peak RSS
is read from the kernel (``ru_maxrss`` of the child). Frames stream, so the
two peaks should be about equal.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

from common import cycled_session, simulated_session


def peak_rss_mb(cmd) -> float:
    script = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
              "stdout=subprocess.DEVNULL); "
              "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", script, *cmd], check=True, capture_output=True,
                         text=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, help="source session (default: a simulated one)")
    ap.add_argument("--counts", nargs="*", type=int, default=[200, 2000])
    a = ap.parse_args()
    source = a.session or simulated_session()
    assert resource  # ru_maxrss is in KiB on Linux
    print("| frames | peak RSS (MB) | .rrd size (MB) |\n|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for n in a.counts:
            s = cycled_session(source, n, Path(d) / f"s{n}")
            rrd = Path(d) / f"s{n}.rrd"
            mb = peak_rss_mb([sys.executable, "-m", "scara_view", "replay", str(s),
                              "--save", str(rrd)])
            print(f"| {n} | {mb:.0f} | {rrd.stat().st_size / 1e6:.0f} |", flush=True)
            rrd.unlink()


if __name__ == "__main__":
    main()
