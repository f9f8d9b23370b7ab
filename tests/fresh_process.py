"""Python code run in a fresh process, for what lasts for a process (malloc settings, arenas)."""

import platform
import subprocess
import sys

#: Whether this is glibc, whose malloc the probes look at.
GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"


def run_probe(code: str, *args: str) -> str:
    """`code` run as ``python -c code args...`` in a fresh interpreter: its stdout."""
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          check=True).stdout
