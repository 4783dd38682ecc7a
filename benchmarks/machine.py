"""The machine a benchmark ran on, for its report: one description for every benchmark."""

from __future__ import annotations

import os
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), else what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "cpu"


def describe(*packages: str) -> str:
    """One line: the CPU, its cores, the 1-minute load average now, Python, the named
    packages' versions (distribution names) and OPENBLAS_NUM_THREADS where it is set."""
    parts = [cpu_model(), f"{os.cpu_count()} cores", f"load {os.getloadavg()[0]:.1f}",
             f"python {platform.python_version()}"]
    for name in packages:
        try:
            parts.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            parts.append(f"no {name}")
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    if threads is not None:
        parts.append(f"OPENBLAS_NUM_THREADS={threads}")
    return ", ".join(parts)
