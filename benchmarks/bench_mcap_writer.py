"""The `.slip.mcap` writer against a baseline commit, side by side: write time, and whether the files
are the same bytes and read back complete (mcap's indexed and streaming readers, rosbags' AnyReader).

A 5-minute simulated walk is analysed once per run; only `mcap_writer.write(job)` is timed, best of
`--repeat` writes in one process, processes of the two versions alternating for `--rounds` rounds.
The baseline's package is taken from git (`git archive`), so both run from one checkout.

Run: python benchmarks/bench_mcap_writer.py [--baseline REF] [--rounds 3] [--repeat 5] [--minutes 5]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# the last commit whose BulkWriter updated mcap's private Writer state (writers/compat_mcap.py)
BASELINE = "ecaadf1"


def worker(log: Path, out: Path, repeat: int) -> None:
    """In a fresh process: analyse `log`, keep the mcap writer's job, time writing it `repeat` times."""
    try:
        from vsfs_cli.api import analyze_log
        from vsfs_cli.config.options import Options

        options = Options(out_dir=out, formats=("mcap",))
    except ImportError:  # the baseline checkout, before the library module became engine.py + api.py
        from vsfs_cli.analyze import AnalyzeOptions, analyze_log  # type: ignore[no-redef]

        options = AnalyzeOptions(out_dir=out, formats=("mcap",))
    from vsfs_cli.writers import mcap_writer

    real, jobs = mcap_writer.write, []

    def capture(job):  # type: ignore[no-untyped-def]
        jobs.append(job)
        return real(job)

    mcap_writer.write = capture
    analyze_log(log, options)
    mcap_writer.write = real
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        [path] = real(jobs[0])
        times.append(time.perf_counter() - t)
    print(json.dumps({"times": times, "path": str(path), "module": mcap_writer.__file__}))


def run(tree: Path, log: Path, out: Path, repeat: int) -> dict[str, object]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, __file__, "--worker", str(log), str(out), "--repeat", str(repeat)],
        capture_output=True, text=True, env=env, check=True, cwd=tree,
    )  # fmt: skip
    result: dict[str, object] = json.loads(done.stdout.strip().splitlines()[-1])
    assert str(result["module"]).startswith(str(tree)), result["module"]  # the intended version ran
    return result


def readback(path: Path) -> dict[str, object]:
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from rosbags.highlevel import AnyReader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics is not None
        indexed = sum(1 for _ in reader.iter_messages())
        stats = summary.statistics.message_count
    with open(path, "rb") as f:
        streamed = sum(
            1 for r in StreamReader(f, validate_crcs=True).records if type(r).__name__ == "Message"
        )
    with AnyReader([path]) as any_reader:
        rosbags = sum(1 for _ in any_reader.messages())
    return {"statistics": stats, "indexed": indexed, "streamed": streamed, "rosbags": rosbags}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--baseline", default=BASELINE, help="git ref of the version to compare with")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--worker", nargs=2, metavar=("LOG", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(Path(args.worker[0]), Path(args.worker[1]), args.repeat)
        return

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_analyze import make_mcap

    with tempfile.TemporaryDirectory(prefix="vsfs-bench-mcap-") as tmp:
        work = Path(tmp)
        log = make_mcap(work, args.minutes)
        old_tree = work / "baseline"
        old_tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline, "vsfs_cli"],
                                 capture_output=True, check=True).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", str(old_tree)], input=archive, check=True)
        times: dict[str, list[float]] = {"baseline": [], "this": []}
        paths: dict[str, Path] = {}
        for _ in range(args.rounds):
            for name, tree in (("baseline", old_tree), ("this", ROOT)):
                result = run(tree, log, work / name, args.repeat)
                times[name].extend(result["times"])  # type: ignore[arg-type]
                paths[name] = Path(str(result["path"]))
        best = {k: min(v) for k, v in times.items()}
        median = {k: statistics.median(v) for k, v in times.items()}
        same = {k: hashlib.sha256(p.read_bytes()).hexdigest() for k, p in paths.items()}
        print(f"log: {args.minutes:g} min simulated walk; baseline {args.baseline}; "
              f"{args.rounds} rounds x {args.repeat} writes each")  # fmt: skip
        for name in times:
            size = paths[name].stat().st_size / 1e6
            print(f"  {name:<8} best {best[name]:.3f} s  median {median[name]:.3f} s  {size:.1f} MB  "
                  f"read back: {readback(paths[name])}")  # fmt: skip
        print(f"  this/baseline: best {best['this'] / best['baseline']:.3f}, "
              f"median {median['this'] / median['baseline']:.3f}")  # fmt: skip
        print(f"  same bytes: {same['this'] == same['baseline']}")


if __name__ == "__main__":
    main()
