"""Regenerate samples/handheld.tum: a small, deterministic, noisy handheld-style walk.

Inputs for the README and `make demo`; not expected outputs of anything. Run:
    .venv/bin/python samples/make_samples.py
"""

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def main() -> None:
    """Write samples/handheld.tum next to this file."""
    rng = np.random.default_rng(2026)
    n = 120
    t = np.arange(n) / 15.0  # 15 Hz, 8 s
    # Walk along a gentle S-curve, looking ahead, with sway and a little shake.
    x = 0.6 * t
    y = 0.8 * np.sin(0.5 * t)
    z = 1.6 + 0.03 * np.sin(2 * np.pi * 1.8 * t)
    yaw = np.arctan2(np.gradient(y, t), np.gradient(x, t))
    pitch = np.radians(-5 + 2 * np.sin(0.7 * t))
    roll = np.radians(3 * np.sin(2 * np.pi * 0.9 * t))
    # World: z up. Camera (OpenCV axes) looks along its +z: build R_wc from a yaw-pitch-roll body
    # frame (x forward, y left, z up) and the fixed body-to-camera axes change.
    body = Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll])
    body_from_cam = Rotation.from_matrix([[0, 0, 1], [-1, 0, 0], [0, -1, 0]])
    R_wc = body * body_from_cam
    noise = Rotation.from_rotvec(rng.normal(scale=np.radians(0.7), size=(n, 3)))
    R_noisy = R_wc * noise
    p = np.c_[x, y, z] + rng.normal(scale=0.01, size=(n, 3))
    q = R_noisy.as_quat()  # xyzw, as TUM wants
    q[rng.random(n) < 0.3] *= -1  # sign flips, as matrix-to-quaternion converters produce
    out = Path(__file__).with_name("handheld.tum")
    with out.open("w") as f:
        f.write("# camsmooth sample: noisy handheld walk, 15 Hz, world z up, world_from_cam\n")
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for row in np.c_[t, p, q]:
            f.write(" ".join(f"{v:.9f}" for v in row) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
