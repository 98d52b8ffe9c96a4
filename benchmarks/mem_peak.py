"""Where a run's peak memory is: `vsfs analyze LOG --format csv` in this process, its resident set
sampled from a thread, and at each new high the main thread's stack (the vsfs frames) kept.

    python benchmarks/mem_peak.py LOG [--detector fused] [--every 0.005] [--top 12]

Prints the peak (bytes and MiB) with the stack it was reached in, then per innermost vsfs function the
highest RSS seen while it ran (with --traced: the bytes alive), highest first: the stages to bring
down, in order. The sampler sees
the RSS every few ms, so a temporary shorter than that may be missed; the figures are the process's
own (the interpreter, imports, pandas), comparable with /usr/bin/time's maximum resident set only
roughly (that one also sees what the sampler misses).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import threading
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_bytes() -> int:
    with open("/proc/self/statm", "rb") as f:
        return int(f.read().split()[1]) * PAGE


def vsfs_stack(frame: object) -> list[str]:
    """The frames of vsfs_cli's own code on `frame`'s stack, outermost first, as module:function:line."""
    out = []
    f = frame
    while f is not None:
        code = f.f_code  # type: ignore[attr-defined]
        path = code.co_filename
        if "vsfs_cli" in path:
            mod = path[path.rindex("vsfs_cli") :].removesuffix(".py").replace("/", ".")
            out.append(f"{mod}:{code.co_name}:{f.f_lineno}")  # type: ignore[attr-defined]
        f = f.f_back  # type: ignore[attr-defined]
    return out[::-1]


class Sampler(threading.Thread):
    def __init__(self, every: float, traced: bool) -> None:
        super().__init__(daemon=True)
        self.every = every
        self.traced = traced
        self.main = threading.main_thread().ident
        self.stop = threading.Event()
        self.peak, self.peak_stack = 0, [""]
        self.by_function: dict[str, int] = {}

    def run(self) -> None:
        while not self.stop.wait(self.every):
            if self.traced:  # the highest live traced bytes since the last sample, then from here
                rss = tracemalloc.get_traced_memory()[1]
                tracemalloc.reset_peak()
            else:
                rss = rss_bytes()
            frame = sys._current_frames().get(self.main or 0)
            stack = vsfs_stack(frame) if frame is not None else []
            where = stack[-1].rsplit(":", 1)[0] if stack else "(outside vsfs)"
            self.by_function[where] = max(self.by_function.get(where, 0), rss)
            if rss > self.peak:
                self.peak, self.peak_stack = rss, stack


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log", type=Path)
    ap.add_argument("--detector", default="fused")
    ap.add_argument("--every", type=float, default=0.005, help="s between samples")
    ap.add_argument("--top", type=int, default=12)
    ap.add_argument(
        "--traced",
        action="store_true",
        help="the bytes tracemalloc sees alive (numpy's arrays included) instead of the RSS: "
        "exact, whatever malloc keeps, but slower",
    )
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from vsfs_cli.api import analyze_log
    from vsfs_cli.config.options import Options

    out = Path(tempfile.mkdtemp(prefix="mem_peak_"))
    if args.traced:
        tracemalloc.start()
    sampler = Sampler(args.every, args.traced)
    sampler.start()
    t = time.perf_counter()
    try:
        analyze_log(args.log, Options(out_dir=out, formats=("csv",), detector=args.detector))
    finally:
        sampler.stop.set()
        sampler.join()
        shutil.rmtree(out, ignore_errors=True)
    what = "traced" if args.traced else "RSS"
    took = time.perf_counter() - t
    print(f"{args.log}: {took:.1f} s, peak {what} {sampler.peak} B = {sampler.peak / 2**20:.0f} MiB")
    print("  at: " + "\n      ".join(sampler.peak_stack))
    print(f"highest {what} per innermost vsfs function:")
    ranked = sorted(sampler.by_function.items(), key=lambda kv: -kv[1])[: args.top]
    for where, rss in ranked:
        print(f"  {rss / 2**20:7.0f} MiB  {where}")


if __name__ == "__main__":
    main()
