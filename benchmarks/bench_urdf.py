"""Kinematics from /joint_states + URDF (issue 23): vsfs's numpy transforms against URDF libraries.

    python benchmarks/bench_urdf.py --yourdfpy PYTHON --pin PYTHON

PYTHON: the interpreter of a venv with that library (`pip install yourdfpy`, `pip install pin`); either
may be left out. One short physics walk, published in the robot layout (/tf, one link per joint) and
in the joints layout (/joint_states, /robot_description): base_link -> l_sole, r_sole, l_ft, imu_link
at every joint-state stamp, from
- the simulator's own /tf, read back (the reference),
- vsfs (readers/urdf.py: the URDF parsed once, every joint's transform for all samples in numpy),
- each library's forward kinematics, one configuration at a time, as its API has it,
and the time of each for an hour at 500 Hz (1.8M configurations; the libraries' loop timed on
--samples of them and scaled). Install sizes: `du` of each venv's site-packages, less numpy's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

FRAMES = ("l_sole", "r_sole", "l_ft", "imu_link")
HOUR = 1_800_000  # 500 Hz x 3600 s

# Run in the library's venv: argv = library, urdf path, npz of names + q; writes poses and the time.
CHILD = r"""
import json, sys, time
import numpy as np
lib, urdf, data, out = sys.argv[1:5]
frames = json.loads(sys.argv[5])
z = np.load(data)
names, q = [str(n) for n in z["names"]], z["q"]
pos = np.empty((len(frames), len(q), 3)); rot = np.empty((len(frames), len(q), 3, 3))
if lib == "yourdfpy":
    import yourdfpy
    robot = yourdfpy.URDF.load(urdf, build_scene_graph=True, load_meshes=False, load_collision_meshes=False)
    t = time.perf_counter()
    for k in range(len(q)):
        robot.update_cfg(dict(zip(names, q[k])))
        for i, f in enumerate(frames):
            m = robot.get_transform(frame_to=f, frame_from="base_link")
            pos[i, k], rot[i, k] = m[:3, 3], m[:3, :3]
else:
    import pinocchio as pin
    model = pin.buildModelFromUrdf(urdf)
    d = model.createData()
    idx = [model.joints[model.getJointId(n)].idx_q for n in names]
    fid = [model.getFrameId(f) for f in frames]
    base = model.getFrameId("base_link")
    x = pin.neutral(model)
    t = time.perf_counter()
    for k in range(len(q)):
        x[idx] = q[k]
        pin.forwardKinematics(model, d, x)
        pin.updateFramePlacements(model, d)
        inv = d.oMf[base].inverse()
        for i, f in enumerate(fid):
            m = inv * d.oMf[f]
            pos[i, k], rot[i, k] = m.translation, m.rotation
elapsed = time.perf_counter() - t
np.savez(out, pos=pos, rot=rot, elapsed=elapsed)
"""


def _rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    r0 = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1)
    r1 = np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1)
    r2 = np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)
    return np.stack([r0, r1, r2], -2)


def _site_mb(python: str) -> float:
    code = "import site, sys; print(site.getsitepackages()[0])"
    site = subprocess.run([python, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    total = int(subprocess.run(["du", "-sk", site], capture_output=True, text=True).stdout.split()[0])
    numpy = sum(int(subprocess.run(["du", "-sk", str(p)], capture_output=True, text=True).stdout.split()[0])
                for p in Path(site).glob("numpy*"))  # fmt: skip
    return (total - numpy) / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--yourdfpy", metavar="PYTHON")
    ap.add_argument("--pin", metavar="PYTHON")
    ap.add_argument("--samples", type=int, default=2000, help="configurations the libraries' loops time")
    args = ap.parse_args()

    from vsfs_cli.align.tftree import TfTree
    from vsfs_cli.model.params import ChannelParams
    from vsfs_cli.model.signals import JointStates
    from vsfs_cli.readers import read_log
    from vsfs_cli.readers.urdf import joint_transforms, parse_urdf
    from vsfs_cli.sim.physics import PatchSpec, Scenario, simulate_physics, write_physics
    from vsfs_cli.sim.physics.logs import with_layout

    scn = Scenario(name="bench_urdf", steps=4, patches=(PatchSpec(mu=0.05, stance=2),), seed=3)
    sim = simulate_physics(scn, "robot", 30, 500.0)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        tf_log = write_physics(sim, work / "tf" / "walk.mcap")[0]
        js_sim = with_layout(sim, "joints")
        js_log = write_physics(js_sim, work / "js" / "walk.mcap")[0]
        urdf_path = js_log.with_suffix(".urdf")
        text = urdf_path.read_text()
        ch = js_sim.channels["joint_states"]
        names = [k.split(":", 1)[1] for k in ch.fields if k.startswith("position:")]
        q = np.column_stack([ch.fields[f"position:{n}"] for n in names])
        stamps = np.asarray(ch.header_ns, dtype=np.int64)
        tree = TfTree(read_log(tf_log, ChannelParams()).transforms)  # type: ignore[arg-type]
        ref = {f: tree.pose_below("base_link", f, stamps) for f in FRAMES}
        urdf = parse_urdf(text)
        states = JointStates(tuple(names), stamps, stamps, q)
        ours_tree = TfTree(joint_transforms(urdf, states, FRAMES, "/js"))
        rows = []

        def error(pos: np.ndarray, rot: np.ndarray) -> tuple[float, float]:
            dp = max(float(np.abs(pos[i] - ref[f][0]).max()) for i, f in enumerate(FRAMES))
            dr = max(float(np.abs(rot[i] - _rot(ref[f][1])).max()) for i, f in enumerate(FRAMES))
            return dp, dr

        ours = [ours_tree.pose_below("base_link", f, stamps) for f in FRAMES]
        dp, dr = error(np.array([p for p, _ in ours]), np.array([_rot(r) for _, r in ours]))
        # an hour of samples: the walk's configurations repeated
        reps = -(-HOUR // len(q))
        hour_ns = np.arange(HOUR, dtype=np.int64) * 2_000_000
        big = JointStates(tuple(names), hour_ns, hour_ns, np.tile(q, (reps, 1))[:HOUR])
        t = time.perf_counter()
        joint_transforms(urdf, big, FRAMES, "/js")
        hour = time.perf_counter() - t
        rows.append(("vsfs (numpy, all samples at once)", dp, dr, hour, 0.0))
        n = min(args.samples, len(q))
        np.savez(work / "q.npz", names=np.array(names), q=q[:n])
        for lib, python in (("yourdfpy", args.yourdfpy), ("pin", args.pin)):
            if not python:
                continue
            out = work / f"{lib}.npz"
            subprocess.run([python, "-c", CHILD, lib, str(urdf_path), str(work / "q.npz"), str(out),
                            json.dumps(FRAMES)], check=True)  # fmt: skip
            z = np.load(out)
            saved = {f: (ref[f][0], ref[f][1]) for f in FRAMES}
            for f in FRAMES:  # compare the first n samples
                ref[f] = (saved[f][0][:n], saved[f][1][:n])
            dp, dr = error(z["pos"], z["rot"])
            ref.update(saved)
            rows.append(
                (
                    f"{lib} (one configuration a call)",
                    dp,
                    dr,
                    float(z["elapsed"]) * HOUR / n,
                    _site_mb(python),
                )
            )
    print(f"{len(q)} joint-state samples of a {len(q) / 500:.1f} s walk; base_link -> {', '.join(FRAMES)}")
    print(
        "| FK | max position error vs the sim's /tf, m | max rotation-matrix error | an hour at 500 Hz, s "
        "| install beyond numpy, MB |"
    )
    print("|---|---|---|---|---|")
    for name, dp, dr, s, mb in rows:
        size = f"{mb:.0f}" if mb else "0 (the standard library's XML parser)"
        print(f"| {name} | {dp:.1e} | {dr:.1e} | {s:.1f} | {size} |")


if __name__ == "__main__":
    main()
