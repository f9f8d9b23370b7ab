"""Peak memory of `scara-view replay` over long sessions (default pipeline, default logging).

    python benchmarks/bench_memory.py [--session DIR] [--counts 1000 5000 20000]
                                      [--split-every N] [--no-images] [--no-encoders]

A long session is built cheaply: the frames of a 40-frame 640x480 simulated
session (or DIR), hard-linked cyclically with a frames.csv, and the source's
encoders.csv stretched over the new duration. Each replay runs in its own
process and its peak RSS is the kernel's (``ru_maxrss`` of the child), so
what is measured is what a user's replay would take. The last column is the
peak relative to the first count's: bounded memory keeps it near 1.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import cycled_session, simulated_session


def peak_rss_mb(cmd) -> float:
    """Peak resident memory (MB) of `cmd`, run as a child of a small Python process."""
    script = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
              "stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL); "
              "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", script, *cmd], check=True, capture_output=True,
                         text=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0  # KiB on Linux


def stretch_encoders(source: Path, dest: Path, duration: float) -> None:
    """The source's encoder samples repeated over `duration` seconds (times kept increasing)."""
    lines = (source / "encoders.csv").read_text().splitlines()
    header, rows = lines[0], [r.split(",") for r in lines[1:] if r.strip()]
    cols = header.split(",")
    ti = cols.index("t")
    t = np.array([float(r[ti]) for r in rows])
    period = t[-1] - t[0] + (t[1] - t[0] if len(t) > 1 else 1.0)
    out = [header]
    k = 0
    while True:
        for r, tk in zip(rows, t, strict=True):
            tt = tk - t[0] + k * period
            if tt > duration:
                (dest / "encoders.csv").write_text("\n".join(out) + "\n")
                return
            out.append(",".join(f"{tt:.4f}" if i == ti else c for i, c in enumerate(r)))
        k += 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--session", type=Path, help="source session (default: a simulated 640x480 one)")
    ap.add_argument("--counts", nargs="*", type=int, default=[1000, 5000, 20000])
    ap.add_argument("--split-every", type=int, default=0)
    ap.add_argument("--no-images", action="store_true")
    ap.add_argument("--no-encoders", action="store_true")
    a = ap.parse_args()
    source = a.session or simulated_session(size="640x480")
    extra = (["--split-every", str(a.split_every)] if a.split_every else []) + \
        (["--no-images"] if a.no_images else [])
    print(f"source {source}; replay options: {' '.join(extra) or '(defaults)'}; "
          f"encoders: {'no' if a.no_encoders else 'yes'}")
    print("| frames | peak RSS (MB) | vs first | .rrd size (MB) |\n|---|---|---|---|")
    first = None
    with tempfile.TemporaryDirectory() as d:
        for n in a.counts:
            s = cycled_session(source, n, Path(d) / f"s{n}")
            if not a.no_encoders and (source / "encoders.csv").is_file():
                stretch_encoders(source, s, 2.0 * n)
            rrd = Path(d) / f"s{n}.rrd"
            mb = peak_rss_mb([sys.executable, "-m", "scara_view", "replay", str(s),
                              "--save", str(rrd), *extra])
            first = first or mb
            size = sum(p.stat().st_size for p in Path(d).glob(f"s{n}*.rrd")) / 1e6
            print(f"| {n} | {mb:.0f} | {mb / first:.2f}x | {size:.0f} |", flush=True)
            for p in Path(d).glob(f"s{n}*.rrd"):
                p.unlink()


if __name__ == "__main__":
    main()
