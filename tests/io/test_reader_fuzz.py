"""Every reader, fed anything: a trajectory or one CamsmoothError line, never another exception.

Hypothesis mutates valid files of each format (bytes flipped, lines cut, numbers replaced by
hostile values, JSON values swapped for other types) and reads them back.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import camsmooth as cs
from camsmooth.io.nerfstudio import gl_camera_to_world

HOSTILE = ["nan", "inf", "-inf", "1e400", "9" * 400, "", "x", "0x10", "1,5", "--1", "1e-400", "\u00a0",
           "0", "-0", "1e308", "\ufeff1"]


def _traj(n: int = 6) -> cs.Trajectory:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(n, 4))
    cam = cs.Camera(640, 480, 500.0, 500.0, 320.0, 240.0)
    return cs.Trajectory(1.3e9 + np.arange(n) / 10, q / np.linalg.norm(q, axis=1, keepdims=True),
                         rng.normal(size=(n, 3)), cameras=cam, names=[f"f{i}.png" for i in range(n)])


@pytest.fixture(scope="module")
def seeds(tmp_path_factory) -> dict[str, bytes]:
    d = tmp_path_factory.mktemp("seeds")
    t = _traj()
    out = {}
    for name, kw in (("a.tum", {}), ("a.csv", {}), ("a.json", {}), ("camera_path.json", {}),
                     ("transforms.json", {}), ("k.txt", {"format": "kitti"})):
        cs.write(t, d / name, **kw)
        out[name] = (d / name).read_bytes()
    c2w = gl_camera_to_world(t)
    out["cams.json"] = json.dumps([{"file_path": f"f{i}.png", "transform": m[:3].tolist()}
                                   for i, m in enumerate(c2w)]).encode()
    return out


def _read(path: Path, name: str) -> None:
    fmt = {"k.txt": "kitti"}.get(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            cs.read(path, format=fmt)
        except cs.CamsmoothError as exc:
            assert "\n" not in str(exc), str(exc)


TEXT = ["a.tum", "a.csv", "k.txt"]
JSONS = ["a.json", "camera_path.json", "transforms.json", "cams.json"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(TEXT + JSONS), data=st.data())
def test_mutated_files_give_a_trajectory_or_one_line(tmp_path, seeds, name, data):
    raw = bytearray(seeds[name])
    kind = data.draw(st.sampled_from(["flip", "cut", "token", "bytes"]))
    if kind == "flip" and raw:
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw[i] = data.draw(st.integers(0, 255))
    elif kind == "cut":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    elif kind == "token":
        text = raw.decode()
        tokens = text.replace(",", " , ").split(" ")
        for _ in range(data.draw(st.integers(1, 4))):
            i = data.draw(st.integers(0, len(tokens) - 1))
            tokens[i] = data.draw(st.sampled_from(HOSTILE))
        raw = bytearray(" ".join(tokens).replace(" , ", ",").encode())
    else:
        raw = bytearray(data.draw(st.binary(max_size=300)))
    path = tmp_path / name
    path.write_bytes(bytes(raw))
    _read(path, name)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=5),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4),
    max_leaves=12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(JSONS), data=st.data())
def test_json_values_of_the_wrong_kind_give_one_line(tmp_path, seeds, name, data):
    doc = json.loads(seeds[name])

    def paths(x, prefix=()):
        yield prefix
        if isinstance(x, dict):
            for k, v in x.items():
                yield from paths(v, prefix + (k,))
        elif isinstance(x, list):
            for i, v in enumerate(x[:3]):
                yield from paths(v, prefix + (i,))

    where = data.draw(st.sampled_from(list(paths(doc))))
    value = data.draw(JSON_VALUES)
    if not where:
        doc = value
    else:
        node = doc
        for k in where[:-1]:
            node = node[k]
        node[where[-1]] = value
    path = tmp_path / name
    path.write_text(json.dumps(doc, allow_nan=True))
    _read(path, name)


def test_deep_nesting_and_huge_numbers_give_one_line(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(cs.CamsmoothError):
        cs.read(p)
    p = tmp_path / "bom.tum"
    p.write_bytes(b"\xef\xbb\xbf0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n")
    assert len(cs.read(p)) == 2  # a BOM is not "not a number"
