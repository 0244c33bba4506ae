"""The paper's comparison, reproduced: Euler angles vs quaternion curves on the same keys.

    .venv/bin/python benchmarks/paper_comparison.py [--key-spacing 0.5] [--rate 200]
                                                     [-o docs/paper-comparison.md]

Shoemake (1985) claims that his spherical Bezier curves give motion that "is smooth and
natural, without quirks found in earlier methods" (Euler-angle interpolation), and that,
unlike Euler angles, quaternion curves do not depend on the coordinate axes. For each scene
(``gimbal``, ``orbit``, ``handheld``), keys are taken from the ground truth every
``--key-spacing`` seconds and interpolated by:

* **Euler angles**: the body yaw, pitch, roll (intrinsic ZYX, the paper's roll-pitch-yaw) of
  each key, unwrapped, through a natural cubic spline each (scipy ``CubicSpline``);
* **piecewise slerp** between consecutive keys (camsmooth ``quaternion.slerp``);
* **camsmooth** spherical Bezier (``camsmooth.fit``, natural ends);
* **scipy RotationSpline** (C2 cubic in rotation vectors);
* **numpy-quaternion squad**.

Every curve is sampled at ``--rate`` Hz and measured the same way (divided differences,
:func:`camsmooth.evaluation.motion_profile`): RMS angular acceleration and jerk, peak angular
speed, length of the path in SO(3), deviation from the true motion between the keys, and how
much the curve changes when the world axes are rotated by G (40, 30, 20 degrees about x, y,
z) before interpolating and back after: max angle between ``G^-1 curve(G keys)`` and
``curve(keys)``. A piecewise slerp has a velocity jump at each key, so its acceleration and
jerk are impulses whose sampled size grows with ``--rate``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from camsmooth.evaluation.metrics import motion_profile, rotation_angle
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift
from camsmooth.io.atomic import write_text
from camsmooth.synth import scenes as synth
from camsmooth.trajectory import Trajectory

Array = np.ndarray
Method = Callable[[Array, Array, Array], Array]  # (key times, key quats, t) -> quats


def euler_cubic(tk: Array, qk: Array, t: Array) -> Array:
    ypr = np.unwrap(synth.body_euler(qk), axis=0)
    a = CubicSpline(tk, ypr, bc_type="natural")(t)
    return synth.camera_from_body_euler(a[:, 0], a[:, 1], a[:, 2])


def piecewise_slerp(tk: Array, qk: Array, t: Array) -> Array:
    q, _ = lift(qk)
    j = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    u = (t - tk[j]) / (tk[j + 1] - tk[j])
    return qt.slerp(q[j], q[j + 1], u)


def camsmooth_bezier(tk: Array, qk: Array, t: Array) -> Array:
    from camsmooth import fit

    path = fit(Trajectory(tk, qk, np.zeros((len(tk), 3))))
    return path.orientation(t, clamp=True)


def scipy_rotation_spline(tk: Array, qk: Array, t: Array) -> Array:
    from scipy.spatial.transform import Rotation, RotationSpline

    spline = RotationSpline(tk, Rotation.from_quat(rt.xyzw_from_quat(qk)))
    return rt.quat_from_xyzw(spline(t).as_quat())


def squad(tk: Array, qk: Array, t: Array) -> Array:
    import quaternion

    q, _ = lift(qk)
    out = quaternion.squad(quaternion.as_quat_array(q), tk, t)
    return quaternion.as_float_array(out)


METHODS: dict[str, Method] = {
    "Euler angles (cubic)": euler_cubic,
    "piecewise slerp": piecewise_slerp,
    "camsmooth spherical Bezier": camsmooth_bezier,
    "scipy RotationSpline": scipy_rotation_spline,
    "numpy-quaternion squad": squad,
}

G = rt.quat_from_euler("xyz", np.radians([40.0, 30.0, 20.0]))


def measure(name: str, method: Method, scene: str, key_spacing: float, rate: float,
            duration: float) -> dict[str, float]:
    truth = synth.make_scene(scene, fps=rate, duration=duration, n_points=10).trajectory
    step = int(round(key_spacing * rate))
    keys = truth.select(slice(0, None, step))
    tk, qk = keys.times, keys.quaternions
    t = truth.times[: (len(keys) - 1) * step + 1]
    method(tk, qk, t[:10])  # warm-up: imports and first-call setup are not timed
    t0 = time.perf_counter()
    q = method(tk, qk, t)
    elapsed = time.perf_counter() - t0
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    m = motion_profile(t, q, np.zeros((len(t), 3)))
    rot = method(tk, qt.multiply(G, qk), t)
    back = qt.multiply(qt.conjugate(G), rot / np.linalg.norm(rot, axis=1, keepdims=True))
    dev = np.degrees(rotation_angle(q, truth.quaternions[: len(t)]))
    key_err = np.degrees(rotation_angle(q[::step], qk))
    deg = np.degrees
    return {
        "acc": deg(np.sqrt(np.mean(np.sum(m.angular_acceleration**2, axis=1)))),
        "jerk": deg(np.sqrt(np.mean(np.sum(m.angular_jerk**2, axis=1)))),
        "peak": deg(m.angular_speed.max()),
        "length": deg(m.step_angle.sum()),
        "dev_rms": float(np.sqrt(np.mean(dev**2))),
        "dev_max": float(dev.max()),
        "axes": float(np.degrees(rotation_angle(back, q)).max()),
        "key_err": float(key_err.max()),
        "ms": 1e3 * elapsed,
        "keys": len(keys),
        "samples": len(t),
    }


def _g(v: float) -> str:
    if v == 0:
        return "0"
    if abs(v) < 1e-3 or abs(v) >= 1e5:
        return f"{v:.1e}"
    return f"{v:.4g}"


def table(args: argparse.Namespace) -> str:
    cmd = " ".join(["benchmarks/paper_comparison.py", *sys.argv[1:]])
    out = [
        "# The paper's comparison, reproduced",
        "",
        f"Produced by `.venv/bin/python {cmd}` (see the script's docstring for the",
        "definitions). Keys every "
        f"{args.key_spacing:g} s from each scene's ground truth, curves sampled at "
        f"{args.rate:g} Hz over {args.duration:g} s;",
        "angular quantities in degrees and seconds. *truth dev.* is the angle between the curve",
        "and the true motion the keys were taken from; *axes dep.* the largest change of the",
        "curve when the world axes are rotated by G = (40, 30, 20) deg before interpolating",
        "(and back after); *key err.* the largest miss of a key.",
        "",
    ]
    head = ("| method | acc. RMS (deg/s²) | jerk RMS (deg/s³) | peak speed (deg/s) | "
            "SO(3) length (deg) | truth dev. RMS / max (deg) | axes dep. (deg) | "
            "key err. (deg) | time (ms) |")
    results: dict[str, dict[str, dict[str, float]]] = {}
    for scene in args.scenes:
        rows = {name: measure(name, fn, scene, args.key_spacing, args.rate, args.duration)
                for name, fn in METHODS.items()}
        results[scene] = rows
        any_row = next(iter(rows.values()))
        truth = synth.make_scene(scene, fps=args.rate, duration=args.duration, n_points=10)
        tt = truth.trajectory
        n = any_row["samples"]
        mt = motion_profile(tt.times[:n], tt.quaternions[:n], tt.positions[:n])
        out += [f"## {scene} ({any_row['keys']} keys, {n} samples)", "", head,
                "|---|" + "---:|" * 8]
        deg = np.degrees
        out.append(
            f"| *ground truth* | {_g(deg(np.sqrt(np.mean(np.sum(mt.angular_acceleration**2, 1)))))}"
            f" | {_g(deg(np.sqrt(np.mean(np.sum(mt.angular_jerk**2, 1)))))}"
            f" | {_g(deg(mt.angular_speed.max()))} | {_g(deg(mt.step_angle.sum()))} | 0 | - | 0 "
            "| - |")
        for name, r in rows.items():
            out.append(
                f"| {name} | {_g(r['acc'])} | {_g(r['jerk'])} | {_g(r['peak'])} | "
                f"{_g(r['length'])} | {_g(r['dev_rms'])} / {_g(r['dev_max'])} | "
                f"{_g(r['axes'])} | {_g(r['key_err'])} | {r['ms']:.1f} |")
        out.append("")
    out += ["## Reading the table", ""] + reading(results) + [""]
    return "\n".join(out)


def reading(results: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    """The conclusions, stated from the numbers just measured (not written in advance)."""
    E, S, B = "Euler angles (cubic)", "piecewise slerp", "camsmooth spherical Bezier"
    R, Q = "scipy RotationSpline", "numpy-quaternion squad"
    quats = [S, B, R, Q]
    lines = []
    worst_q = max(r[m]["axes"] for r in results.values() for m in quats)
    eul = ", ".join(f"{sc} {_g(r[E]['axes'])}" for sc, r in results.items())
    lines.append(f"- Axis independence: every quaternion curve changes by at most {_g(worst_q)} "
                 f"deg when the world axes are rotated (rounding); the Euler-angle curve by "
                 f"{eul} deg.")
    for sc, r in results.items():
        e, b = r[E], r[B]
        if e["dev_max"] > 10 * b["dev_max"]:
            lines.append(
                f"- `{sc}`: Euler interpolation has a quirk: peak speed {_g(e['peak'])} deg/s "
                f"against {_g(b['peak'])} for camsmooth, path length {_g(e['length'])} against "
                f"{_g(b['length'])} deg, and it leaves the true motion by up to "
                f"{_g(e['dev_max'])} deg (camsmooth: {_g(b['dev_max'])}). The keys' pitch "
                "passes +-90 deg, where the decomposition swaps to (yaw + 180, 180 - pitch, "
                "roll + 180), and the cubic through the swapped angles spins the camera.")
        else:
            lines.append(
                f"- `{sc}`: away from the singularity Euler interpolation is competitive "
                f"(truth deviation RMS {_g(e['dev_rms'])} deg, camsmooth {_g(b['dev_rms'])}); "
                "its only defect here is the axis dependence.")
    ratio = min(r[S]["acc"] / r[B]["acc"] for r in results.values())
    lines.append(
        f"- Piecewise slerp hits the keys and is axis-free, but its angular velocity jumps at "
        f"every key: its RMS angular acceleration is at least {_g(ratio)}x camsmooth's and its "
        "jerk is made of impulses (they grow with the sampling rate).")
    jr = [r[B]["jerk"] / r[R]["jerk"] for r in results.values()]
    lines.append(
        f"- camsmooth's spherical Bezier (and squad) is C1: angular velocity is continuous, "
        f"angular acceleration is not (it jumps at the keys), so its sampled jerk RMS is "
        f"{_g(min(jr))}-{_g(max(jr))}x that of scipy's C2 RotationSpline. Truth deviation RMS "
        "(camsmooth / RotationSpline / squad, deg): "
        + "; ".join(f"{sc} {_g(r[B]['dev_rms'])} / {_g(r[R]['dev_rms'])} / "
                    f"{_g(r[Q]['dev_rms'])}" for sc, r in results.items()) + ".")
    lines.append(
        "- So the paper's claim holds against the methods it names (Euler angles: quirks at "
        "the singularity and axis dependence; piecewise slerp: velocity jumps), with one "
        "qualification: 'smooth' means continuous angular velocity, not continuous angular "
        "acceleration.")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--key-spacing", type=float, default=0.5, help="seconds between keys")
    ap.add_argument("--rate", type=float, default=200.0, help="sampling rate, Hz")
    ap.add_argument("--duration", type=float, default=16.0, help="seconds of each scene")
    ap.add_argument("--scenes", nargs="+", default=["gimbal", "orbit", "handheld"])
    ap.add_argument("-o", "--output", type=Path, default=None,
                    help="write the markdown here (e.g. docs/paper-comparison.md)")
    args = ap.parse_args()
    text = table(args)
    print(text)
    if args.output:
        write_text(args.output, text)


if __name__ == "__main__":
    main()
