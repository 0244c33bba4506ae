"""The paper's comparison, reproduced: Euler angles vs quaternion curves on the same keys.

    .venv/bin/python benchmarks/paper_comparison.py [--key-spacing 0.5] [--rate 200]
                                                     [--throughput-samples 1000000] [--repeats 3]
                                                     [-o docs/paper-comparison.md]

Shoemake (1985) claims that his spherical Bezier curves give motion that "is smooth and
natural, without quirks found in earlier methods" (Euler-angle interpolation), and that,
unlike Euler angles, quaternion curves do not depend on the coordinate axes. For each scene
(``gimbal``, ``orbit``, ``handheld`` from :mod:`camsmooth.synth.scenes`, and
``stop-and-go``, defined here: see :func:`stop_and_go`), keys are taken from the ground truth
every ``--key-spacing`` seconds (``stop-and-go`` adds the start and end of each quick turn)
and interpolated by:

* **Euler angles**: the body yaw, pitch, roll (intrinsic ZYX, the paper's roll-pitch-yaw) of
  each key, unwrapped, through a natural cubic spline each (scipy ``CubicSpline``);
* **piecewise slerp** between consecutive keys (camsmooth ``quaternion.slerp``);
* **camsmooth spherical Bezier** (``camsmooth.fit``, natural ends; Shoemake's, C1);
* **camsmooth C2** (``camsmooth.fit(..., curve="c2")``, natural ends; the same segments with
  control points solved for continuous angular acceleration, :mod:`camsmooth.curves.c2`);
* **scipy RotationSpline** (C2 cubic in rotation vectors);
* **numpy-quaternion squad**.

Every curve is sampled at ``--rate`` Hz and measured the same way (divided differences,
:func:`camsmooth.evaluation.motion_profile`): RMS angular acceleration and jerk, peak angular
speed, length of the path in SO(3), deviation from the true motion between the keys, and how
much the curve changes when the world axes are rotated by G (40, 30, 20 degrees about x, y,
z) before interpolating and back after: max angle between ``G^-1 curve(G keys)`` and
``curve(keys)``. A piecewise slerp has a velocity jump at each key, so its acceleration and
jerk are impulses whose sampled size grows with ``--rate``; so are the jerk impulses of a
curve whose angular acceleration jumps at the keys.

Further measures:

* **key err.**: the largest angle between the curve and a key, at the key's time.
* **acc. jump**: the largest jump of the angular acceleration at an interior key,
  ``|alpha(t_k+) - alpha(t_k-)|`` (deg/s^2), and the same divided by the largest
  ``|alpha(t_k+-)|`` over the keys (*rel.*). Measured where each method offers it:
  camsmooth's curves by their exact Taylor jets on each side (segment ``k-1`` at ``u = 1``,
  segment ``k`` at ``u = 0``: ``alpha_body = 4 Im(q* q_uu/2) / h^2``, no step at all);
  scipy's RotationSpline by its own ``__call__(t, order=2)`` at ``t_k +- e`` and
  ``t_k +- 2e`` (``e`` = 1e-6 of the key step), extrapolated linearly to ``t_k`` on each
  side; the methods without derivatives (Euler angles, slerp, squad) by one-sided finite
  differences of the curve sampled at ``t_k +- j d``, ``j = 0..5``, ``d`` = 1/50 of the
  shorter neighbouring key step: ``alpha_body(t_k+-) = r''(0)`` with
  ``r(s) = rotvec(q_k* q(t_k + s))`` (exact at the key, where ``r = 0``), by the fourth-order
  one-sided formula. The same finite differences applied to camsmooth's curves give the
  floor of that measure (reported in the reading). Where the angular velocity itself jumps
  (piecewise slerp: the same differences, first order) the acceleration is an impulse at
  the key, and the table gives the velocity jump instead.
* **off-arc max**: for each key segment, the largest angle between the curve sampled at
  ``--rate`` and the great arc joining the segment's two keys (the shortest rotation from
  the sample to any point of that arc); the largest over all segments. On ``stop-and-go``
  every key lies on one great circle (one rotation axis), so there it is the overshoot: how
  far the curve swings past the keys, including any drift during a hold (where the two keys
  are the same rotation). On the other scenes it is how far the curve bulges away from the
  arcs, with the ground truth's own value for reference.
* **throughput**: on the ``orbit`` keys, each method's build time and its evaluation of
  ``--throughput-samples`` evenly spaced times (best of ``--repeats``), samples per second.
  For camsmooth: ``PosePath.sample(t)`` (the fast polynomial table: first call builds it),
  ``PosePath.sample(t, exact=True)`` (De Casteljau), and the exact ``angular_acceleration``
  jets; sampling also evaluates the (zero) positions.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

import camsmooth.synth as synth
from camsmooth.errors import CamsmoothError
from camsmooth.evaluation import motion_profile, rotation_angle
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt
from camsmooth.geometry.lift import lift
from camsmooth.io.atomic import write_text
from camsmooth.trajectory import Trajectory

Array = np.ndarray
Evaluator = Callable[[Array], Array]  # t -> quats (M, 4)
Builder = Callable[[Array, Array], Evaluator]  # (key times, key quats) -> evaluator

E, S, B, C = "Euler angles (cubic)", "piecewise slerp", "camsmooth spherical Bezier", "camsmooth C2"
R, Q = "scipy RotationSpline", "numpy-quaternion squad"
STOP = "stop-and-go"


def euler_cubic(tk: Array, qk: Array) -> Evaluator:
    spline = CubicSpline(tk, np.unwrap(synth.body_euler(qk), axis=0), bc_type="natural")

    def evaluate(t: Array) -> Array:
        a = spline(t)
        return synth.camera_from_body_euler(a[:, 0], a[:, 1], a[:, 2])

    return evaluate


def piecewise_slerp(tk: Array, qk: Array) -> Evaluator:
    q, _ = lift(qk)

    def evaluate(t: Array) -> Array:
        j = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
        u = (t - tk[j]) / (tk[j + 1] - tk[j])
        return qt.slerp(q[j], q[j + 1], u)

    return evaluate


def camsmooth_path(tk: Array, qk: Array, curve: str):  # -> PosePath
    from camsmooth import fit

    return fit(Trajectory(tk, qk, np.zeros((len(tk), 3))), curve=curve)


def camsmooth_bezier(tk: Array, qk: Array) -> Evaluator:
    path = camsmooth_path(tk, qk, "bezier")
    return lambda t: path.orientation(t, clamp=True)


def camsmooth_c2(tk: Array, qk: Array) -> Evaluator:
    path = camsmooth_path(tk, qk, "c2")
    return lambda t: path.orientation(t, clamp=True)


def rotation_spline(tk: Array, qk: Array):  # -> scipy RotationSpline
    from scipy.spatial.transform import Rotation, RotationSpline

    return RotationSpline(tk, Rotation.from_quat(rt.xyzw_from_quat(qk)))


def scipy_rotation_spline(tk: Array, qk: Array) -> Evaluator:
    spline = rotation_spline(tk, qk)
    return lambda t: rt.quat_from_xyzw(spline(t).as_quat())


def squad(tk: Array, qk: Array) -> Evaluator:
    import quaternion

    q, _ = lift(qk)
    keys = quaternion.as_quat_array(q)
    # numpy-quaternion has no separate build step: every call sets up and evaluates
    return lambda t: quaternion.as_float_array(quaternion.squad(keys, tk, t))


METHODS: dict[str, Builder] = {
    E: euler_cubic,
    S: piecewise_slerp,
    B: camsmooth_bezier,
    C: camsmooth_c2,
    R: scipy_rotation_spline,
    Q: squad,
}

G = rt.quat_from_euler("xyz", np.radians([40.0, 30.0, 20.0]))

# -- the stop-and-go scene -----------------------------------------------------------------

# Quick turns (start s, length s, angle deg) about one axis, with holds between them, then a
# slow turn: the keys at a quick turn's start and end are 0.05-0.1 s apart, the others
# --key-spacing apart.
STOP_AND_GO_TURNS = ((2.0, 0.1, 40.0), (4.5, 0.1, -30.0), (7.0, 0.1, 60.0), (9.5, 0.05, 20.0),
                     (11.0, 3.0, 90.0))
STOP_AND_GO_AXIS = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
STOP_AND_GO_BASE = rt.quat_from_euler("xyz", np.radians([80.0, 10.0, 30.0]))


def _smootherstep(x: Array) -> Array:
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


def stop_and_go(times: Array) -> tuple[Array, Array]:
    """Ground truth ``(M, 4)`` of the stop-and-go scene at ``times``, and the key times it
    adds (each turn's start and end). The camera turns about one world axis by the quintic
    smootherstep of each turn (zero velocity and acceleration at both ends), holding still
    between turns."""
    theta = np.zeros_like(times)
    extra = []
    for start, length, deg in STOP_AND_GO_TURNS:
        theta += np.radians(deg) * _smootherstep((times - start) / length)
        extra += [start, start + length]
    rot = qt.exp(0.5 * theta[:, None] * STOP_AND_GO_AXIS)
    return qt.multiply(rot, STOP_AND_GO_BASE), np.array(extra)


@dataclass
class Scene:
    """Ground truth sampled at the rate and the indices of its samples taken as keys."""

    name: str
    times: Array
    quaternions: Array
    key_index: Array


def scene(name: str, rate: float, duration: float, key_spacing: float) -> Scene:
    step = int(round(key_spacing * rate))
    if name == STOP:
        times = synth.scene_times(rate, duration=duration)
        q, extra = stop_and_go(times)
        q, _ = lift(q)
        idx = set(range(0, len(times), step))
        idx |= {int(round(x * rate)) for x in extra if x <= times[-1]}
        key_index = np.array(sorted(idx))
    else:
        truth = synth.make_scene(name, fps=rate, duration=duration, n_points=10).trajectory
        times, q = truth.times, truth.quaternions
        key_index = np.arange(0, len(times), step)
    n = key_index[-1] + 1  # up to the last key
    return Scene(name, times[:n], q[:n], key_index)


# -- measures ------------------------------------------------------------------------------


def off_arc(t: Array, q: Array, tk: Array, qk: Array) -> Array:
    """Per sample, the angle (rad) between ``q(t)`` and the great arc joining the keys of its
    segment (0 on the arc between them)."""
    keys, _ = lift(qk)
    j = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    q0, q1 = keys[j], keys[j + 1]
    rel = qt.multiply(qt.conjugate(q0), q1)  # the segment's turn, in q0's frame
    rel = np.where(rel[:, :1] < 0, -rel, rel)
    half = np.linalg.norm(rel[:, 1:], axis=1)  # sin of the half angle
    phi = np.arctan2(half, rel[:, 0])  # the arc's length on S^3
    n = rel[:, 1:] / np.maximum(half, 1e-300)[:, None]
    p = qt.multiply(qt.conjugate(q0), q)
    p = np.where(p[:, :1] < 0, -p, p)
    y = np.sum(p[:, 1:] * n, axis=1)
    perp = np.linalg.norm(p[:, 1:] - y[:, None] * n, axis=1)
    psi = np.arctan2(y, p[:, 0])  # where the projection onto the arc's circle falls
    inside = (psi >= 0.0) & (psi <= phi) & (phi > 1e-12)
    to_circle = 2.0 * np.arctan2(perp, np.hypot(p[:, 0], y))
    to_ends = np.minimum(qt.angle(q, q0), qt.angle(q, q1))
    return np.where(inside, to_circle, to_ends)


_D1 = np.array([-137.0, 300.0, -300.0, 200.0, -75.0, 12.0]) / 60.0  # f'(0), error O(d^5)
_D2 = np.array([45.0, -154.0, 214.0, -156.0, 61.0, -10.0]) / 12.0  # f''(0), error O(d^4)


def _one_sided(q_k: Array, q_steps: Array, d: Array) -> tuple[Array, Array]:
    """Body angular velocity (rad/s) and acceleration (rad/s^2) at a key from the curve at
    ``t_k + j d``, ``j = 0..5`` (``q_steps (6, K, 4)``, ``d (K,)``, negative for the left
    side): one-sided differences of ``r = rotvec(q_k* q)``, whose first and second
    derivatives at the key (where ``r = 0``) are exactly the body velocity and acceleration."""
    r = np.stack([rt.rotvec_from_quat(qt.multiply(qt.conjugate(q_k), qj)) for qj in q_steps])
    return (np.tensordot(_D1, r, axes=1) / d[:, None],
            np.tensordot(_D2, r, axes=1) / (d * d)[:, None])


@dataclass
class Sides:
    """Body angular velocity (rad/s) and acceleration (rad/s^2) just before and just after
    every interior key, ``(K, 3)`` each."""

    w_left: Array
    w_right: Array
    a_left: Array
    a_right: Array


def fd_sides(evaluate: Evaluator, tk: Array) -> Sides:
    """Both sides of every interior key by one-sided finite differences of the curve sampled
    at ``t_k +- j d``, ``d`` = 1/50 of the shorter neighbouring key step."""
    inner = tk[1:-1]
    d = np.minimum(np.diff(tk)[:-1], np.diff(tk)[1:]) / 50.0
    j = np.arange(6)[:, None]
    right_t, left_t = inner + j * d, inner - j * d
    q = evaluate(np.concatenate([right_t.ravel(), left_t.ravel()]))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    qr, ql = q[: right_t.size].reshape(6, -1, 4), q[right_t.size:].reshape(6, -1, 4)
    # the key itself from the right-hand evaluation (both sides meet there: C0)
    w_right, a_right = _one_sided(qr[0], qr, d)
    w_left, a_left = _one_sided(qr[0], ql, -d)
    return Sides(w_left, w_right, a_left, a_right)


def jet_jumps(curve) -> tuple[Array, Array]:  # noqa: ANN001 - a SphericalBezier
    """Exact body angular acceleration (rad/s^2) on both sides of every interior key of a
    camsmooth spherical Bezier (or C2) curve, from De Casteljau's Taylor jets: segment ``k-1``
    at ``u = 1`` and segment ``k`` at ``u = 0``, ``alpha_b = 2 Im(q* q'') = 4 Im(q* c2)/h^2``
    with ``c2`` the jet's second coefficient in ``u``."""
    from camsmooth.curves.sbezier import de_casteljau_jet

    def body(seg: Array, u: float) -> Array:
        jet = de_casteljau_jet(curve.keys[seg], curve.a[seg], curve.b[seg], curve.keys[seg + 1],
                               np.full(len(seg), u), 2)
        h = np.diff(curve.times)[seg][:, None]
        return 4.0 * qt.multiply(qt.conjugate(jet[0]), jet[2])[:, 1:] / h**2

    n = len(curve)
    return body(np.arange(0, n - 2), 1.0), body(np.arange(1, n - 1), 0.0)


def scipy_jumps(spline, tk: Array) -> tuple[Array, Array]:  # noqa: ANN001 - RotationSpline
    """scipy's own angular acceleration (``order=2``) on both sides of every interior key, at
    ``t_k +- e`` and ``+- 2e`` extrapolated linearly to ``t_k`` (the error is of order e^2)."""
    inner = tk[1:-1]
    e = 1e-6 * np.minimum(np.diff(tk)[:-1], np.diff(tk)[1:])

    def side(sign: float) -> Array:
        a1 = spline(inner + sign * e, 2)
        a2 = spline(inner + 2.0 * sign * e, 2)
        return 2.0 * a1 - a2

    return side(-1.0), side(1.0)


def acceleration_jumps(name: str, tk: Array, qk: Array, evaluate: Evaluator) -> dict[str, object]:
    """The largest jump of the angular acceleration at an interior key (deg/s^2), against the
    largest |alpha| beside a key, and how it was measured; ``impulse`` where the angular
    velocity itself jumps (then the acceleration is a Dirac impulse at the key, and its
    one-sided values say nothing), with the largest velocity jump (deg/s) by finite
    differences for every method."""
    fd = fd_sides(evaluate, tk)
    w_jump = np.linalg.norm(fd.w_right - fd.w_left, axis=1).max()
    w_scale = max(float(np.linalg.norm(fd.w_left, axis=1).max()), 1e-300)
    if name in (B, C):
        curve = camsmooth_path(tk, qk, "bezier" if name == B else "c2").orientation_curve
        left, right = jet_jumps(curve)
        how = "jets"
    elif name == R:
        left, right = scipy_jumps(rotation_spline(tk, qk), tk)
        how = "scipy order=2"
    else:
        left, right = fd.a_left, fd.a_right
        how = "fin. diff."
    jump = float(np.linalg.norm(right - left, axis=1).max())
    scale = max(float(np.linalg.norm(left, axis=1).max()), float(np.linalg.norm(right, axis=1).max()),
                1e-300)
    return {"jump": float(np.degrees(jump)), "jump_rel": jump / scale, "how": how,
            "w_jump": float(np.degrees(w_jump)), "impulse": bool(w_jump > 1e-6 * w_scale),
            "fd_jump": float(np.degrees(np.linalg.norm(fd.a_right - fd.a_left, axis=1).max()))}


def measure(name: str, build: Builder, sc: Scene) -> dict[str, object]:
    tk, qk = sc.times[sc.key_index], sc.quaternions[sc.key_index]
    t = sc.times
    try:
        build(tk, qk)(t[:10])  # warm-up: imports and first-call setup are not timed
    except CamsmoothError as exc:
        return {"failed": str(exc)}
    t0 = time.perf_counter()
    evaluate = build(tk, qk)
    q = evaluate(t)
    elapsed = time.perf_counter() - t0
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    m = motion_profile(t, q, np.zeros((len(t), 3)))
    rot = build(tk, qt.multiply(G, qk))(t)
    back = qt.multiply(qt.conjugate(G), rot / np.linalg.norm(rot, axis=1, keepdims=True))
    dev = np.degrees(rotation_angle(q, sc.quaternions))
    key_err = np.degrees(rotation_angle(q[sc.key_index], qk))
    deg = np.degrees
    out: dict[str, object] = {
        "acc": deg(np.sqrt(np.mean(np.sum(m.angular_acceleration**2, axis=1)))),
        "jerk": deg(np.sqrt(np.mean(np.sum(m.angular_jerk**2, axis=1)))),
        "peak": deg(m.angular_speed.max()),
        "length": deg(m.step_angle.sum()),
        "dev_rms": float(np.sqrt(np.mean(dev**2))),
        "dev_max": float(dev.max()),
        "off_arc": float(deg(off_arc(t, q, tk, qk).max())),
        "axes": float(np.degrees(rotation_angle(back, q)).max()),
        "key_err": float(key_err.max()),
        "ms": 1e3 * elapsed,
    }
    out.update(acceleration_jumps(name, tk, qk, evaluate))
    out["q"] = q
    return out


def hold_drift(sc: Scene, q: Array) -> float | None:
    """The largest angle (deg) between the curve and the held rotation during holds more than
    one key away from any motion: key segments that do not turn, between segments that do
    not turn either (``None`` when the scene has no such hold)."""
    tk, qk = sc.times[sc.key_index], sc.quaternions[sc.key_index]
    still = qt.angle(qk[:-1], qk[1:]) < 1e-9
    far = still & np.concatenate([[True], still[:-1]]) & np.concatenate([still[1:], [True]])
    j = np.clip(np.searchsorted(tk, sc.times, side="right") - 1, 0, len(tk) - 2)
    inside = far[j]
    if not inside.any():
        return None
    return float(np.degrees(qt.angle(q[inside], qk[j[inside]]).max()))


def truth_row(sc: Scene) -> dict[str, float]:
    tk, qk = sc.times[sc.key_index], sc.quaternions[sc.key_index]
    mt = motion_profile(sc.times, sc.quaternions, np.zeros((len(sc.times), 3)))
    deg = np.degrees
    return {
        "acc": deg(np.sqrt(np.mean(np.sum(mt.angular_acceleration**2, 1)))),
        "jerk": deg(np.sqrt(np.mean(np.sum(mt.angular_jerk**2, 1)))),
        "peak": deg(mt.angular_speed.max()),
        "length": deg(mt.step_angle.sum()),
        "off_arc": float(deg(off_arc(sc.times, sc.quaternions, tk, qk).max())),
    }


# -- throughput ----------------------------------------------------------------------------


def _time(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def throughput(sc: Scene, samples: int, repeats: int) -> list[tuple[str, float, float, str]]:
    """``(method, build s, evaluate s, note)`` on the keys of ``sc``, ``samples`` times: the
    best of ``repeats`` rounds, each round timing every entry once (so that a busy spell of
    the machine does not fall on one method only)."""
    tk, qk = sc.times[sc.key_index], sc.quaternions[sc.key_index]
    t = np.linspace(tk[0], tk[-1], samples)
    part = t[: max(1, samples // 100)]  # the jets are slower: a hundredth, scaled
    entries = []  # (name, build, evaluate, scale of the evaluation time, note)
    first = {}
    for name, build in METHODS.items():
        if name in (B, C):
            curve = "bezier" if name == B else "c2"
            path = camsmooth_path(tk, qk, curve)
            first[name] = _time(lambda p=path: p.sample(t))  # builds the polynomial table
            build_fn = partial(camsmooth_path, tk, qk, curve)
            entries += [
                (f"{name}: `sample(t)`", build_fn, lambda p=path: p.sample(t), 1.0,
                 "exact: too few samples per segment for the table"
                 if path.fast_table_error is None
                 else f"fast table (error {path.fast_table_error:.1e} rad)"),
                (f"{name}: `sample(t, exact=True)`", build_fn,
                 lambda p=path: p.sample(t, exact=True), 1.0, "De Casteljau"),
                (f"{name}: `angular_acceleration(t)`", build_fn,
                 lambda p=path: p.angular_acceleration(part), len(t) / len(part),
                 f"exact jets (timed on {len(part)}, scaled)"),
            ]
        else:
            evaluate = build(tk, qk)
            evaluate(t[:10])  # warm-up
            entries.append((name, lambda b=build: b(tk, qk), lambda ev=evaluate: ev(t), 1.0,
                            "setup in every call" if name == Q else ""))
    best_build = [float("inf")] * len(entries)
    best_eval = [float("inf")] * len(entries)
    for _ in range(repeats):
        for i, (_, build_fn, eval_fn, scale, _) in enumerate(entries):
            best_build[i] = min(best_build[i], _time(build_fn))
            best_eval[i] = min(best_eval[i], scale * _time(eval_fn))
    rows = []
    for i, (name, _, _, _, note) in enumerate(entries):
        base = name.split(":")[0]
        if base in first and name.endswith("`sample(t)`"):
            rows.append((f"{base}: `sample(t)`, first call", best_build[i], first[base],
                         "builds the fast table"))
        rows.append((name, best_build[i], best_eval[i], note))
    return rows


# -- the document --------------------------------------------------------------------------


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
        "and the true motion the keys were taken from; *off-arc* the largest angle between the",
        "curve and the great arc joining the two keys of its segment (on `stop-and-go`, where",
        "every key lies on one great circle, the overshoot past the keys); *axes dep.* the",
        "largest change of the curve when the world axes are rotated by G = (40, 30, 20) deg",
        "before interpolating (and back after); *key err.* the largest miss of a key;",
        "*acc. jump* the largest jump of the angular acceleration at a key (and *rel.*, against",
        "the largest angular acceleration beside a key), measured by camsmooth's exact jets",
        "(*jets*), scipy's own second derivative (*scipy order=2*) or one-sided finite",
        "differences of the curve (*fin. diff.*); *impulse* where the angular velocity itself",
        "jumps; *time* builds the curve and samples it.",
        "",
        "`stop-and-go` (defined in the script): the camera turns about one axis in quick turns",
        "of " + ", ".join(f"{d:+g} deg in {ln:g} s" for _, ln, d in STOP_AND_GO_TURNS[:-1])
        + f" with holds between them, then {STOP_AND_GO_TURNS[-1][2]:+g} deg in "
        f"{STOP_AND_GO_TURNS[-1][1]:g} s; the start and end of each turn are keys too, so two "
        "keys sit 0.05-0.1 s apart inside each quick turn.",
        "",
    ]
    head = ("| method | acc. RMS (deg/s²) | jerk RMS (deg/s³) | peak speed (deg/s) | "
            "SO(3) length (deg) | truth dev. RMS / max (deg) | off-arc max (deg) | "
            "axes dep. (deg) | key err. (deg) | acc. jump (deg/s²) | rel. | measured by | "
            "time (ms) |")
    results: dict[str, dict[str, dict[str, object]]] = {}
    scenes = {}
    for name in args.scenes:
        sc = scene(name, args.rate, args.duration, args.key_spacing)
        scenes[name] = sc
        rows = {m: measure(m, fn, sc) for m, fn in METHODS.items()}
        for r in rows.values():
            if "q" in r:
                r["drift"] = hold_drift(sc, r["q"])
        if "q" in rows[C] and "q" in rows[R]:
            diff = np.degrees(qt.angle(rows[C]["q"], rows[R]["q"]))
            tk = sc.times[sc.key_index]
            mid = (sc.times >= tk[2]) & (sc.times <= tk[-3])  # away from the end segments
            rows[C]["vs_R"] = float(diff.max())
            rows[C]["vs_R_mid"] = float(diff[mid].max())
            rows[R]["end_acc"] = np.degrees(np.linalg.norm(
                rotation_spline(tk, sc.quaternions[sc.key_index])(tk[[0, -1]], 2), axis=1))
        results[name] = rows
        tr = truth_row(sc)
        out += [f"## {name} ({len(sc.key_index)} keys, {len(sc.times)} samples)", "", head,
                "|---|" + "---:|" * 10 + "---|---:|"]
        out.append(
            f"| *ground truth* | {_g(tr['acc'])} | {_g(tr['jerk'])} | {_g(tr['peak'])} | "
            f"{_g(tr['length'])} | 0 | {_g(tr['off_arc'])} | - | 0 | - | - | - | - |")
        for m, r in rows.items():
            if "failed" in r:
                out.append(f"| {m} | failed: {r['failed']} |" + " |" * 11)
                continue
            out.append(
                f"| {m} | {_g(r['acc'])} | {_g(r['jerk'])} | {_g(r['peak'])} | "
                f"{_g(r['length'])} | {_g(r['dev_rms'])} / {_g(r['dev_max'])} | "
                f"{_g(r['off_arc'])} | {_g(r['axes'])} | {_g(r['key_err'])} | {jump_cells(r)} | "
                f"{r['ms']:.1f} |")
        out.append("")
        rows["truth"] = tr
    tp = None
    tp_scene = "orbit" if "orbit" in scenes else args.scenes[0]
    if args.throughput_samples > 0:
        tp = throughput(scenes[tp_scene], args.throughput_samples, args.repeats)
        n = args.throughput_samples
        out += [f"## Sampling throughput ({tp_scene} keys, {n:g} evenly spaced times)", "",
                f"Best of {args.repeats} rounds on this machine, one process, measured in the same "
                "run as the tables above (each round times every entry once). *build* fits the "
                f"curve to the keys; *evaluate* computes the {n:g} orientations. On a shared "
                "machine these times vary by up to about 2x from run to run: compare orders of "
                "magnitude, not digits.", "",
                "| method | build (ms) | evaluate (ms) | samples/s | note |", "|---|---:|---:|---:|---|"]
        for name, tb, te, note in tp:
            out.append(f"| {name} | {1e3 * tb:.2f} | {1e3 * te:.1f} | {n / te:.3g} | {note} |")
        out.append("")
    out += ["## Reading the table", ""] + reading(results, tp, args) + [""]
    return "\n".join(out)


def jump_cells(r: dict[str, object]) -> str:
    """The acceleration-jump cells: value, relative, how; an impulse where the velocity jumps."""
    if r["impulse"]:
        return f"impulse (ω jumps {_g(r['w_jump'])} deg/s) | - | {r['how']}"
    return f"{_g(r['jump'])} | {_g(r['jump_rel'])} | {r['how']}"


def reading(results: dict[str, dict[str, dict[str, object]]],
            tp: list[tuple[str, float, float, str]] | None, args: argparse.Namespace) -> list[str]:
    """The conclusions, stated from the numbers just measured (not written in advance)."""
    quats = [S, B, C, R, Q]
    lines = []
    failed = [f"{m} on `{sc}`" for sc, r in results.items() for m in METHODS if "failed" in r[m]]
    if failed:
        lines.append(f"- Failed to build: {', '.join(failed)} (see the tables).")
    ok = {sc: [m for m in METHODS if "failed" not in r[m]] for sc, r in results.items()}
    worst_q = max(r[m]["axes"] for sc, r in results.items() for m in quats if m in ok[sc])
    eul = ", ".join(f"{sc} {_g(r[E]['axes'])}" for sc, r in results.items())
    lines.append(f"- Axis independence: every quaternion curve changes by at most {_g(worst_q)} "
                 f"deg when the world axes are rotated (rounding); the Euler-angle curve by "
                 f"{eul} deg. Every method hits its keys (largest miss "
                 f"{_g(max(r[m]['key_err'] for sc, r in results.items() for m in ok[sc]))} deg).")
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
        elif sc != STOP:
            lines.append(
                f"- `{sc}`: away from the singularity Euler interpolation is competitive "
                f"(truth deviation RMS {_g(e['dev_rms'])} deg, camsmooth {_g(b['dev_rms'])}); "
                "its only defect here is the axis dependence.")
    ratio = min(r[S]["acc"] / r[B]["acc"] for r in results.values())
    wj = ", ".join(f"{sc} {_g(r[S]['w_jump'])}" for sc, r in results.items())
    lines.append(
        f"- Piecewise slerp hits the keys and is axis-free, but its angular velocity jumps at "
        f"every key (by up to {wj} deg/s): its RMS angular acceleration is at least "
        f"{_g(ratio)}x camsmooth's and its acceleration and jerk are impulses (their sampled "
        "size grows with the sampling rate).")
    smooth = [sc for sc in results if sc != STOP and C in ok[sc]]
    if smooth:
        rb = [results[sc][B]["jump_rel"] for sc in smooth]
        rc = [results[sc][C]["jump_rel"] for sc in smooth]
        jr = [results[sc][B]["jerk"] / results[sc][C]["jerk"] for sc in smooth]
        lines.append(
            "- C1 against C2: Shoemake's spherical Bezier (and squad) is C1: angular velocity "
            f"is continuous, angular acceleration jumps at the keys, by up to {_g(min(rb))}-"
            f"{_g(max(rb))} of its size (camsmooth's exact jets; largest jump "
            + ", ".join(f"{sc} {_g(results[sc][B]['jump'])}" for sc in smooth)
            + " deg/s²). camsmooth C2's jumps are at most "
            f"{_g(max(rc))} relative ("
            + ", ".join(f"{sc} {_g(results[sc][C]['jump'])}" for sc in smooth)
            + f" deg/s²: rounding). So the Bezier's sampled jerk RMS is {_g(min(jr))}-"
            f"{_g(max(jr))}x the C2 curve's (deg/s³, Bezier / C2 / ground truth: "
            + "; ".join(f"{sc} {_g(results[sc][B]['jerk'])} / {_g(results[sc][C]['jerk'])}"
                        f" / {_g(results[sc]['truth']['jerk'])}" for sc in smooth)
            + "); truth deviation RMS (deg, Bezier / C2; the C2 curve is "
            + ("closer to the true motion on every scene" if all(
                results[sc][C]["dev_rms"] < results[sc][B]["dev_rms"] for sc in smooth)
               else "not closer on every scene") + "): "
            + "; ".join(f"{sc} {_g(results[sc][B]['dev_rms'])} / {_g(results[sc][C]['dev_rms'])}"
                        for sc in smooth) + ").")
        err = max(abs(results[sc][B]["fd_jump"] / results[sc][B]["jump"] - 1.0) for sc in smooth)
        floor = max(results[sc][C]["fd_jump"] for sc in smooth)
        eul = max(results[sc][E]["jump_rel"] for sc in smooth)
        lines.append(
            f"- The finite differences used for Euler angles, slerp and squad, applied to "
            f"camsmooth's curves, give the Bezier's exact jumps within {_g(100 * err)} % and "
            f"{_g(floor)} deg/s² on the C2 curve (exact: rounding): that is their floor, "
            "which grows with the curve's higher derivatives. Euler angles (a cubic spline "
            f"in each angle, so C2) read at most {_g(eul)} relative, of that kind; squad "
            "jumps like the Bezier.")
        rr = [results[sc][R]["jump_rel"] for sc in smooth]
        lines.append(
            f"- camsmooth C2 against scipy's RotationSpline: both are C2 (RotationSpline's own "
            f"second derivative jumps by at most {_g(max(rr))} relative, the accuracy of the "
            f"+-e extrapolation; camsmooth C2's {_g(max(rc))}) and both axis-free (at most "
            f"{_g(max(results[sc][m]['axes'] for sc in smooth for m in (C, R)))} deg). They are "
            "different curves through the same keys (they differ by up to "
            + ", ".join(f"{sc} {_g(results[sc][C]['vs_R'])}" for sc in smooth)
            + " deg): RotationSpline is a cubic in rotation vectors relative to each key, "
            "camsmooth C2 a spherical Bezier (slerps). Truth deviation RMS (deg, C2 / "
            "RotationSpline): "
            + "; ".join(f"{sc} {_g(results[sc][C]['dev_rms'])} / {_g(results[sc][R]['dev_rms'])}"
                        for sc in smooth)
            + "; jerk RMS (deg/s³): "
            + "; ".join(f"{sc} {_g(results[sc][C]['jerk'])} / {_g(results[sc][R]['jerk'])}"
                        for sc in smooth)
            + ". camsmooth's C2 curve also carries the rest of its paths (fast table, "
            "constant speed, smoothing, exports).")
    if STOP in results:
        r = results[STOP]
        over = ", ".join(f"{m} {_g(r[m]['off_arc'])}" for m in ok[STOP])
        lines.append(f"- `{STOP}` (holds and quick turns about one axis, two keys 0.05-0.1 s "
                     f"apart in each quick turn): every interpolating cubic overshoots the quick "
                     f"turns into the holds beside them; overshoot past the keys (deg): {over}.")
        if B in ok[STOP] and C in ok[STOP]:
            b, c = r[B], r[C]
            less = "less" if b["off_arc"] < c["off_arc"] else "more"
            drift = ", ".join(f"{m} {_g(r[m]['drift'])}" for m in ok[STOP]
                              if r[m].get("drift") is not None)
            lines.append(
                f"  Shoemake's C1 curve overshoots {less} than the C2 curve ({_g(b['off_arc'])} "
                f"against {_g(c['off_arc'])} deg; truth deviation RMS {_g(b['dev_rms'])} against "
                f"{_g(c['dev_rms'])} deg), and its overshoot stays local: each key's tangent "
                "comes from its two neighbours only, so a hold more than one key away from a "
                "turn stays still, while continuous acceleration couples every key to all the "
                "others and the turns ring on through the holds. Largest drift during those "
                f"holds (deg): {drift}."
                + (f" On one axis RotationSpline and camsmooth C2 nearly coincide (C2 cubics "
                   f"in the angle): {_g(c['vs_R_mid'])} deg apart away from the end segments, "
                   f"{_g(c['vs_R'])} deg at most, near the ends, where RotationSpline's angular "
                   f"acceleration is {_g(r[R]['end_acc'][0])} and {_g(r[R]['end_acc'][1])} "
                   "deg/s² (camsmooth's natural ends: 0)." if "vs_R" in c else ""))
            cubic = [m for m in ok[STOP] if m != S]
            least = min(cubic, key=lambda m: r[m]["off_arc"])
            if least not in (B, C):
                lines.append(
                    f"  Of the cubics, {least} overshoots least here ({_g(r[least]['off_arc'])} "
                    f"deg; truth deviation RMS {_g(r[least]['dev_rms'])} deg)"
                    + (", also C1 and local (its tangents come from the neighbouring keys)."
                       if least == Q else "."))
    lines.append(
        "- When to choose which: the C1 spherical Bezier (`curve='bezier'`, the default) for "
        "stop-and-go motion and keys close in time (less overshoot, and none carried into "
        "holds further away); the C2 curve (`curve='c2'`) for smooth motion, where continuous "
        "angular acceleration matters: gimbals and motion-control rigs (no torque steps at "
        "the keys), motion blur and other quantities computed from the derivatives, "
        "simulated inertia, and no jerk impulses.")
    if tp:
        n = args.throughput_samples
        rate = {name: n / te for name, _, te, _ in tp}
        builds = {name.split(":")[0]: tb for name, tb, _, _ in tp if name.endswith("`sample(t)`")}

        def span(suffix: str) -> str:
            v = [x for name, x in rate.items() if name.endswith(suffix)]
            return f"{min(v):.3g}-{max(v):.3g}"

        others = ", ".join(f"{name} {x:.3g}" for name, x in rate.items() if ":" not in name)
        lines.append(
            f"- Throughput (samples/s): camsmooth's fast table (`sample(t)`, once built) "
            f"{span('`sample(t)`')}, exact De Casteljau {span('exact=True)`')}, exact "
            f"acceleration jets {span('`angular_acceleration(t)`')}; {others}. The two camsmooth "
            "curves share their evaluators (the same segments with other control points), so "
            "the spread between them is timing noise of this machine; the C2 curve costs more "
            f"to build (the solve): {builds[C] * 1e3:.3g} ms against {builds[B] * 1e3:.3g} ms "
            "for the Bezier on the same keys.")
    lines.append(
        "- So the paper's claim holds against the methods it names (Euler angles: quirks at "
        "the singularity and axis dependence; piecewise slerp: velocity jumps), with one "
        "qualification: Shoemake's 'smooth' means continuous angular velocity, not continuous "
        "angular acceleration, which camsmooth's C2 curve adds.")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--key-spacing", type=float, default=0.5, help="seconds between keys")
    ap.add_argument("--rate", type=float, default=200.0, help="sampling rate, Hz")
    ap.add_argument("--duration", type=float, default=16.0, help="seconds of each scene")
    ap.add_argument("--scenes", nargs="+", default=["gimbal", "orbit", "handheld", STOP])
    ap.add_argument("--throughput-samples", type=int, default=1_000_000,
                    help="samples for the throughput table (0: leave it out)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per throughput entry")
    ap.add_argument("-o", "--output", type=Path, default=None,
                    help="write the markdown here (e.g. docs/paper-comparison.md)")
    args = ap.parse_args()
    text = table(args)
    print(text)
    if args.output:
        write_text(args.output, text)


if __name__ == "__main__":
    main()
