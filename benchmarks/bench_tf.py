"""Logs with TF, before and after (issue 20): `vsfs analyze LOG --format csv` with the code of a git
ref (extracted with `git archive`, run from the same venv) and with this tree, interleaved in one run.

    python benchmarks/bench_tf.py LOG [LOG ...] --before main --repeat 3
    python benchmarks/bench_tf.py LOG --profile          # cProfile of this tree's analyze, top entries

Per log and detector (fused, and paper with --paper): best wall time of --repeat fresh processes, their
least CPU time (user + sys: steadier than the wall on a loaded machine) and their largest peak RSS
(/usr/bin/time -v), before / after, and the ratios. A log a side cannot read (or
that runs past --timeout) is reported as such, not left out.
"""

from __future__ import annotations

import argparse
import compileall
import cProfile
import io
import os
import pstats
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def extract(ref: str, into: Path) -> Path:
    """The tree of `ref` (this repository's) as files under `into`."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", ref], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(into, filter="data")
    # byte-compiled once, as the tree measured against it is: else every run of this side compiles
    # its modules at start (runs set PYTHONDONTWRITEBYTECODE), ~0.2 s and ~40 MiB more
    compileall.compile_dir(into / "vsfs_cli", quiet=1)
    return into


def run(tree: Path, log: Path, detector: str, timeout: float) -> tuple[float, float, float] | str:
    """(wall s, peak RSS MiB, CPU s) of one `vsfs analyze` with the code of `tree`, or why it failed."""
    out = Path(tempfile.mkdtemp(prefix="bench_tf_"))
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "vsfs_cli", "analyze", str(log), "--out", str(out),
           "--format", "csv", "--detector", detector]  # fmt: skip
    try:
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=out, timeout=timeout)
        wall = time.perf_counter() - t
    except subprocess.TimeoutExpired:
        return f"over {timeout:.0f} s"
    finally:
        shutil.rmtree(out, ignore_errors=True)
    if proc.returncode != 0:
        return f"exit {proc.returncode}: {proc.stderr.strip().splitlines()[0] if proc.stderr.strip() else ''}"
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    cpu = sum(float(m) for m in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", proc.stderr))
    return wall, (int(rss.group(1)) / 1024 if rss else float("nan")), cpu


def profile(log: Path, top: int) -> str:
    """cProfile of this tree's analyze on `log` (in this process), the `top` entries by own time."""
    sys.path.insert(0, str(ROOT))
    from vsfs_cli.api import analyze_log
    from vsfs_cli.config.options import Options

    out = Path(tempfile.mkdtemp(prefix="bench_tf_"))
    prof = cProfile.Profile()
    prof.enable()
    analyze_log(log, Options(out_dir=out, formats=("csv",), detector="fused"))
    prof.disable()
    shutil.rmtree(out, ignore_errors=True)
    text = io.StringIO()
    pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(top)
    return text.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="+", type=Path)
    ap.add_argument("--before", default="main", help="git ref of the baseline (default main)")
    ap.add_argument("--after", default="", help="git ref to measure (default: this tree as it is)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--paper", action="store_true", help="also --detector paper (fused / paper)")
    ap.add_argument("--timeout", type=float, default=900.0, help="s per run")
    ap.add_argument("--only-after", action="store_true", help="skip the baseline (e.g. the 1-hour log)")
    ap.add_argument("--profile", type=int, metavar="TOP", default=0, help="print a profile instead")
    args = ap.parse_args()
    if args.profile:
        for log in args.logs:
            print(profile(log, args.profile))
        return
    with tempfile.TemporaryDirectory(prefix="bench_tf_before_") as tmp:
        after = extract(args.after, Path(tmp) / "after") if args.after else ROOT
        # the working tree byte-compiled too, as extract's are: an environment with
        # PYTHONDONTWRITEBYTECODE set would otherwise leave this side alone compiling at every start
        compileall.compile_dir(after / "vsfs_cli", quiet=1)
        trees = {"after": after}
        if not args.only_after:
            trees = {"before": extract(args.before, Path(tmp) / "before"), **trees}
        detectors = ["fused", "paper"] if args.paper else ["fused"]
        heads = " | ".join(f"{k} s, cpu s, MiB" for k in trees)
        print(f"| log | detector | {heads} | before / after: wall, cpu |")
        print(f"|---|---|{'---|' * len(trees)}---|")
        for log in args.logs:
            for det in detectors:
                got: dict[str, list[tuple[float, float, float] | str]] = {k: [] for k in trees}
                for _ in range(args.repeat):
                    for name, tree in trees.items():  # interleaved: load drifts hit both alike
                        got[name].append(run(tree, log, det, args.timeout))
                cells, best, cpu = [], {}, {}
                for name, runs in got.items():
                    ok = [r for r in runs if not isinstance(r, str)]
                    if not ok:
                        cells.append(str(runs[0]))
                        continue
                    best[name], cpu[name] = min(r[0] for r in ok), min(r[2] for r in ok)
                    rss = max(r[1] for r in ok)
                    cells.append(f"{best[name]:.2f} s, cpu {cpu[name]:.2f} s, {rss:.0f} MiB")
                ratio = (
                    f"{best['before'] / best['after']:.2f}x, {cpu['before'] / cpu['after']:.2f}x"
                    if len(best) == 2
                    else "-"
                )
                print(f"| {log.parent.name}/{log.name} | {det} | {' | '.join(cells)} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
