"""Start-up time: ``dynsys --help`` and ``import dynsys`` against an eager import of the API.

Before the lazy package (``dynsys/__init__`` importing every analysis), ``import dynsys``
loaded numba and two dozen compiled kernels, so ``dynsys --help`` paid 1.5–5 s before any
work. The baseline here does exactly that import in the same run: every public name of
:mod:`dynsys` resolved at start (``[getattr(dynsys, n) for n in dynsys.__all__]``).

Run ``python benchmarks/bench_startup.py`` (warm disk caches: each command runs once
untimed first); prints the median of 7 fresh processes per command.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

CASES = {
    "dynsys --help": [sys.executable, "-m", "dynsys", "--help"],
    "dynsys classify --help": [sys.executable, "-m", "dynsys", "classify", "--help"],
    "import dynsys": [sys.executable, "-c", "import dynsys"],
    "baseline: eager import of the API": [
        sys.executable, "-c", "import dynsys; [getattr(dynsys, n) for n in dynsys.__all__]"],
}


def _median_seconds(cmd: list[str], repeat: int = 7) -> float:
    subprocess.run(cmd, check=True, capture_output=True)  # warm the OS and numba caches
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    results = {name: _median_seconds(cmd) for name, cmd in CASES.items()}
    base = results["baseline: eager import of the API"]
    print(f"{'command':<36} {'median s':>9} {'baseline / this':>16}")
    for name, seconds in results.items():
        print(f"{name:<36} {seconds:9.3f} {base / seconds:15.1f}x")


if __name__ == "__main__":
    main()
