"""Regenerate the sample logs in this directory, deterministically: python sample_logs/make_samples.py

Both logs are the same walk with the same seed, so they differ only inside the injected slips.
See README.md in this directory for what each file holds.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # run from a checkout without installing

from vsfs_cli.simlogs import write_simulation  # noqa: E402
from vsfs_cli.simulate import GaitSpec, InjectedSlip, simulate  # noqa: E402

# The paper's slow gait (SURALP, 114 kg, SS 0.6 s, DS 0.9 s), three steps. The sensor rates are halved
# from the simulator's defaults (IMU and F/T 500 Hz, ZMP 250 Hz) to keep the samples small; the
# analysis grid stays 1 ms. For full-rate samples drop the three rate arguments (about twice the size).
GAIT = GaitSpec(
    mass=114.0,
    com_height=0.8,
    steps=3,
    single_support=0.6,
    double_support=0.9,
    stand_start=1.5,
    stand_end=1.0,
    imu_rate=500.0,
    ft_rate=500.0,
    zmp_rate=250.0,
    seed=2025,
)

# Friction deficits during stance, on both legs, along x and y of the heading frame.
SLIPS = (
    InjectedSlip(leg="right", start_s=1.65, duration_s=0.3, force_n=25.0, direction_deg=-90.0),
    InjectedSlip(leg="left", start_s=3.1, duration_s=0.2, force_n=40.0, direction_deg=0.0),
    InjectedSlip(leg="right", start_s=4.6, duration_s=0.25, force_n=35.0, direction_deg=90.0),
    InjectedSlip(leg="left", start_s=5.6, duration_s=0.12, force_n=50.0, direction_deg=180.0),
)

SAMPLES = {
    "slow_gait_slips": replace(GAIT, slips=SLIPS),
    "clean_gait": GAIT,
}
FORMATS = (".mcap", ".csv")


def main() -> None:
    for stem, spec in SAMPLES.items():
        sim = simulate(spec)
        for suffix in FORMATS:
            for path in write_simulation(sim, HERE / f"{stem}{suffix}"):
                print(f"{path.relative_to(HERE.parent)}  {path.stat().st_size / 1e3:8.1f} kB")


if __name__ == "__main__":
    main()
