"""One backend switch for the array-API code: NumPy input stays in NumPy (no array_api_compat
wrapper, no torch), and torch tensors go through the same curve functions."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.geometry import quaternion as qt
from camsmooth.geometry import rotations as rt

PROBE = """
import sys
import numpy as np
from camsmooth.curves.hermite import HermiteCurve
from camsmooth.curves.sbezier import SphericalBezier
from camsmooth.geometry import quaternion as qt

t = np.array([0.0, 0.4, 1.0, 1.5, 2.5])
q = np.array([[1, 0, 0, 0], [0.9, 0.1, 0.3, 0], [-0.8, -0.2, 0, -0.4], [0.5, 0.5, 0.5, 0.5], [0, 1, 0, 0]])
s = np.linspace(0.0, 2.5, 11)
SphericalBezier(t, q, "natural").evaluate(s)
SphericalBezier(t, q, "clamped").angular_velocity(s)
HermiteCurve(t, q[:, :3], tangents="bessel").velocity(s)
qt.slerp(q[0], qt.normalize(q[1]), 0.3)
print("LOADED", sorted(m for m in sys.modules if m == "array_api_compat.numpy" or m.split(".")[0] == "torch"))
"""


def test_numpy_curves_load_neither_the_compat_numpy_wrapper_nor_torch():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "LOADED []", done.stdout[-500:]


def test_namespace_of_numpy_input_is_numpy_itself():
    assert qt.namespace(np.zeros(3), 1.0, np.float64(2.0)) is np
    assert not qt.is_tensor(np.zeros(3))
    assert qt.asarray([1, 2]).dtype == np.float64


# ---- torch through the same functions -------------------------------------------------------

def _keys_with_flips(n=9, seed=3):
    """Times, unit keys with random signs, and the same keys lifted by a plain loop."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.2, 0.7, n))
    rv = np.cumsum(rng.normal(scale=0.4, size=(n, 3)), axis=0)
    q = rt.quat_from_rotvec(rv) * rng.choice([-1.0, 1.0], size=(n, 1))
    lifted = q.copy()
    for k in range(1, n):  # each key on the hemisphere of the (lifted) one before it
        if lifted[k] @ lifted[k - 1] < 0:
            lifted[k] = -lifted[k]
    return t, q, lifted


@pytest.mark.parametrize("end", ["natural", "clamped"])
def test_a_tensor_curve_lifts_and_evaluates_like_the_numpy_one(end):
    torch = pytest.importorskip("torch", reason="torch not installed (extra 'torch')")
    t, q, lifted = _keys_with_flips()
    tt, tq = torch.tensor(t), torch.tensor(q)
    assert qt.is_tensor(tq) and "torch" in qt.namespace(tq).__name__
    curve = SphericalBezier(tt, tq, end)
    assert qt.is_tensor(curve.keys)
    np.testing.assert_allclose(curve.keys.numpy(), lifted, atol=1e-15)  # the loop's signs
    s = np.linspace(t[0], t[-1], 57)
    out = curve.evaluate(torch.tensor(s))
    assert qt.is_tensor(out)
    np.testing.assert_allclose(out.numpy(), SphericalBezier(t, q, end).evaluate(s), atol=1e-12)
    np.testing.assert_allclose(curve.evaluate(t).numpy(), lifted, atol=1e-12)  # through the keys


def test_tensor_positions_and_quaternion_functions_match_numpy_and_carry_gradients():
    torch = pytest.importorskip("torch", reason="torch not installed (extra 'torch')")
    t, q, _ = _keys_with_flips()
    p = np.c_[np.sin(t), t**2, np.cos(2 * t)]
    tp = torch.tensor(p, requires_grad=True)
    s = np.linspace(t[0], t[-1], 41)
    curve = HermiteCurve(torch.tensor(t), tp)
    np.testing.assert_allclose(curve.evaluate(t).detach().numpy(), p, atol=1e-12)  # interpolates
    np.testing.assert_allclose(curve.velocity(s).detach().numpy(), HermiteCurve(t, p).velocity(s), atol=1e-12)
    curve.evaluate(s).sum().backward()
    # positions are linear in the keys and the cubic basis sums to 1: d(sum)/dp = samples per axis
    np.testing.assert_allclose(tp.grad.numpy().sum(axis=0), [len(s)] * 3, atol=1e-9)
    tq = torch.tensor(q)
    ang = qt.angle(tq[:-1], tq[1:])
    assert qt.is_tensor(ang)
    # independent: the angle of the relative rotation matrix
    rel = np.swapaxes(rt.matrix_from_quat(q[:-1]), -1, -2) @ rt.matrix_from_quat(q[1:])
    expect = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    np.testing.assert_allclose(ang.numpy(), expect, atol=1e-9)
