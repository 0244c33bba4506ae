"""`fit -o camera_path.json --ns-config outputs/.../config.yml`: the trained world found from a
nerfstudio outputs folder, and the viewer's keyframes.

The peers are transcribed here from nerfstudio's source, not taken from camsmooth:
ns-process-data's ``colmap_to_json`` and the dataparser's orient/centre/scale (what the model
is trained in), ns-render's ``get_path_from_json`` (nerfstudio/cameras/camera_paths.py: the
``camera_to_world`` rows are used as they are, in the dataparser's world) and the viewer's
"Load Path" (nerfstudio/viewer/render_panel.py: ``matrix`` rotated 180 degrees about x into
viser's camera, translation times ``VISER_NERFSTUDIO_SCALE_RATIO`` = 10, transitions summed
by ``compute_transition_times_cumsum``). The fake outputs folder holds a config.yml in
PyYAML's dump form of nerfstudio's config objects (python tags, anchors), as ns-train saves it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from camsmooth import InputError
from camsmooth.cli.main import main
from camsmooth.io.nerfstudio import read_ns_config

VISER_NERFSTUDIO_SCALE_RATIO = 10.0  # nerfstudio/viewer/viewer.py
STAMP = "2024-05-01_120000"


# -- nerfstudio, transcribed ---------------------------------------------------------------------


def ns_colmap_to_json_c2w(R_wc: np.ndarray, c: np.ndarray) -> np.ndarray:
    """nerfstudio.process_data.colmap_utils.colmap_to_json, per image (default world)."""
    w2c = np.eye(4)
    w2c[:3, :3] = R_wc.T
    w2c[:3, 3] = -R_wc.T @ c
    c2w = np.linalg.inv(w2c)
    c2w[0:3, 1:3] *= -1
    c2w = c2w[np.array([0, 2, 1, 3]), :]
    c2w[2, :] *= -1
    return c2w


def ns_applied_transform() -> np.ndarray:
    a = np.eye(4)[:3, :]
    a = a[np.array([0, 2, 1]), :]
    a[2, :] *= -1
    return a


def ns_get_path_from_json(camera_path: dict):
    """nerfstudio.cameras.camera_paths.get_path_from_json (perspective): c2w (N, 3, 4), fx, fy."""
    h = camera_path["render_height"]
    c2ws, fs = [], []
    for camera in camera_path["camera_path"]:
        c2ws.append(np.array(camera["camera_to_world"], dtype=float).reshape(4, 4)[:3])
        fs.append((h / 2.0) / np.tan(camera["fov"] * (np.pi / 180.0) / 2.0))
    return np.array(c2ws), np.array(fs)


def viewer_load_path(json_data: dict):
    """The viewer's Load Path: per keyframe, viser's camera (wxyz, position in the viewer's
    scene scale) and the transition times' running sum (compute_transition_times_cumsum)."""
    Rx_pi = Rotation.from_euler("x", np.pi)
    out = []
    for frame in json_data["keyframes"]:
        m = np.array(frame["matrix"], dtype=float).reshape(4, 4)
        rot = Rotation.from_matrix(m[:3, :3]) * Rx_pi
        out.append({"rotation": rot.as_matrix(), "position": m[:3, 3] * VISER_NERFSTUDIO_SCALE_RATIO,
                    "fov_override": abs(frame["fov"] - json_data.get("default_fov", 0.0)) > 1e-3,
                    "fov": frame["fov"], "aspect": frame["aspect"],
                    "transition": frame.get("override_transition_sec")
                    if frame.get("override_transition_enabled") else None})
    default = json_data.get("default_transition_sec", 0.5)
    total, cumsum = 0.0, [0.0]
    for k in out[1:]:
        total += k["transition"] if k["transition"] is not None else default
        cumsum.append(total)
    if json_data["is_cycle"]:  # the viewer's Loop box (the loader leaves it to the user)
        total += out[0]["transition"] if out[0]["transition"] is not None else default
        cumsum.append(total)
    return out, np.array(cumsum)


# -- a fake outputs folder --------------------------------------------------------------------------

CONFIG = """\
!!python/object:nerfstudio.engine.trainer.TrainerConfig
_target: !!python/name:nerfstudio.engine.trainer.Trainer ''
data: &id001 !!python/object/apply:pathlib.PosixPath
- data
- my scene
experiment_name: my scene
load_config: null
logging: !!python/object:nerfstudio.configs.base_config.LoggingConfig
  local_writer: !!python/object:nerfstudio.configs.base_config.LocalWriterConfig
    _target: !!python/name:nerfstudio.utils.writer.LocalWriter ''
    enable: true
    stats_to_track: !!python/tuple
    - !!python/object/apply:nerfstudio.utils.writer.EventName
      - Train Iter (time)
  relative_log_dir: !!python/object/apply:pathlib.PosixPath []
method_name: nerfacto
output_dir: !!python/object/apply:pathlib.PosixPath
- outputs
pipeline: !!python/object:nerfstudio.pipelines.base_pipeline.VanillaPipelineConfig
  _target: !!python/name:nerfstudio.pipelines.base_pipeline.VanillaPipeline ''
  datamanager: !!python/object:nerfstudio.data.datamanagers.parallel_datamanager.ParallelDataManagerConfig
    _target: !!python/name:nerfstudio.data.datamanagers.parallel_datamanager.ParallelDataManager ''
    camera_res_scale_factor: 1.0
    data: {datamanager_data}
    dataparser: !!python/object:nerfstudio.data.dataparsers.{parser}
      _target: !!python/name:nerfstudio.data.dataparsers.nerfstudio_dataparser.Nerfstudio ''
      auto_scale_poses: true
      center_method: poses
      data: !!python/object/apply:pathlib.PosixPath
      - data
      - nerfstudio
      - poster
      orientation_method: up
      scale_factor: 1.0
    eval_image_indices: !!python/tuple
    - 0
  model: !!python/object:nerfstudio.models.nerfacto.NerfactoModelConfig
    _target: !!python/name:nerfstudio.models.nerfacto.NerfactoModel ''
    collider_params:
      far_plane: 6.0
      near_plane: 2.0
relative_model_dir: !!python/object/apply:pathlib.PosixPath
- nerfstudio_models
timestamp: {stamp}
vis: viewer
"""


def poses(n: int = 24, radius: float = 3.0):
    """An orbit looking at the origin, COLMAP world (world_from_cam, OpenCV axes): R (n, 3, 3), c."""
    R, C = [], []
    for a in np.linspace(0, 2 * np.pi, n, endpoint=False):
        c = np.array([radius * np.cos(a), 0.4 * np.sin(3 * a), radius * np.sin(a)])
        z = -c / np.linalg.norm(c)
        x = np.cross([0.0, -1.0, 0.0], z)
        x /= np.linalg.norm(x)
        R.append(np.column_stack([x, np.cross(z, x), z]))
        C.append(c)
    return np.array(R), np.array(C)


def make_outputs(root: Path, R: np.ndarray, C: np.ndarray, *, datamanager_data: str = "*id001",
                 parser: str = "nerfstudio_dataparser.NerfstudioDataParserConfig", transforms: bool = True):
    """What ns-process-data and ns-train leave for these images: data/my scene/transforms.json,
    outputs/my scene/nerfacto/STAMP/{config.yml, dataparser_transforms.json}. Returns the
    config path and the dataparser's (3x4 transform, scale)."""
    frames = np.array([ns_colmap_to_json_c2w(R[i], C[i]) for i in range(len(R))])
    data = root / "data" / "my scene"
    data.mkdir(parents=True)
    if transforms:
        (data / "transforms.json").write_text(json.dumps({
            "fl_x": 500.0, "fl_y": 500.0, "cx": 320.0, "cy": 240.0, "w": 640, "h": 480,
            "camera_model": "OPENCV", "applied_transform": ns_applied_transform().tolist(),
            "frames": [{"file_path": f"images/frame_{i:05d}.png", "transform_matrix": f.tolist()}
                       for i, f in enumerate(frames)]}))
    # the dataparser: orient ('up' stands in as a fixed rotation), centre on the poses, scale
    rot = Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix()
    transform = np.hstack([rot, (-rot @ frames[:, :3, 3].mean(axis=0))[:, None]])
    moved = transform @ frames
    scale = 1.0 / float(np.abs(moved[:, :3, 3]).max())
    stored = transform @ np.vstack([ns_applied_transform(), [0, 0, 0, 1]])  # current nerfstudio
    run = root / "outputs" / "my scene" / "nerfacto" / STAMP
    run.mkdir(parents=True)
    (run / "dataparser_transforms.json").write_text(json.dumps({"transform": stored.tolist(),
                                                                "scale": scale}, indent=4))
    (run / "config.yml").write_text(CONFIG.format(datamanager_data=datamanager_data, parser=parser,
                                                  stamp=STAMP))
    return run / "config.yml", stored, scale


def write_tum(path: Path, R: np.ndarray, C: np.ndarray, fps: float = 10.0) -> None:
    q = Rotation.from_matrix(R).as_quat()  # xyzw, as TUM files hold them
    rows = [f"{i / fps:.6f} " + " ".join(f"{v:.17g}" for v in (*C[i], *q[i])) for i in range(len(R))]
    path.write_text("\n".join(rows) + "\n")


def expected_model_world(R: np.ndarray, C: np.ndarray, stored: np.ndarray, scale: float):
    """The trained world's OpenGL camera_to_world (3x4) of COLMAP poses: the dataparser's
    transform and scale applied to ns-process-data's camera (nerfstudio_dataparser)."""
    out = []
    for i in range(len(R)):
        c2w_T = ns_colmap_to_json_c2w(R[i], C[i])  # transforms.json world
        m = np.linalg.inv(np.vstack([ns_applied_transform(), [0, 0, 0, 1]]))  # back to COLMAP's
        x = stored @ m @ c2w_T  # = transform @ c2w_T, as the dataparser orients
        x[:3, 3] *= scale
        out.append(x[:3])
    return np.array(out)


# -- tests ------------------------------------------------------------------------------------------


def test_config_yml_fixture_is_yaml_of_that_shape():
    """The fixture is valid YAML whose keys sit where PyYAML puts nerfstudio's (checked with
    PyYAML itself, tags taken as plain values), so the reader is tested on the real form."""
    yaml = pytest.importorskip("yaml", reason="PyYAML (a dev dependency) checks the fixture")

    class Plain(yaml.SafeLoader):
        pass

    def construct(loader, suffix, node):  # noqa: ANN001
        if isinstance(node, yaml.MappingNode):
            return loader.construct_mapping(node, deep=True)
        if isinstance(node, yaml.SequenceNode):
            return loader.construct_sequence(node, deep=True)
        return loader.construct_scalar(node)

    Plain.add_multi_constructor("tag:yaml.org,2002:python/", construct)
    d = yaml.load(CONFIG.format(datamanager_data="*id001",
                                parser="nerfstudio_dataparser.NerfstudioDataParserConfig",
                                stamp=STAMP), Loader=Plain)
    assert d["pipeline"]["datamanager"]["data"] == ["data", "my scene"]
    assert d["pipeline"]["datamanager"]["dataparser"]["data"] == ["data", "nerfstudio", "poster"]
    assert (d["output_dir"], d["experiment_name"], d["timestamp"]) == (["outputs"], "my scene", STAMP)


def test_ns_config_puts_camera_path_in_the_trained_world_and_the_keys_in_the_viewer(
        tmp_path, monkeypatch, capsys):
    R, C = poses()
    config, stored, scale = make_outputs(tmp_path, R, C)
    write_tum(tmp_path / "orbit.tum", R, C)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the data is found from the config's own place
    out = tmp_path / "camera_path.json"
    assert main(["fit", str(tmp_path / "orbit.tum"), "-o", str(out), "--ns-config", str(config),
                 "--fov", "50", "--resolution", "640x480", "-q"]) == 0
    assert "warning" not in capsys.readouterr().err
    d = json.loads(out.read_text())
    # (a) ns-render's cameras: the input poses (an interpolating fit sampled at its own times)
    # in the world the model was trained in
    c2w, f = ns_get_path_from_json(d)
    np.testing.assert_allclose(c2w, expected_model_world(R, C, stored, scale), atol=1e-9)
    np.testing.assert_allclose(f, 240.0 / math.tan(math.radians(25.0)))
    # (b) the viewer's keyframes: the keys, as viser cameras (OpenCV axes) in the viewer's
    # scene scale, passed at the times the video passes them
    keys, cumsum = viewer_load_path(d)
    assert len(keys) == len(R)
    D, Dt = stored[:3, :3], stored[:3, 3]
    for i, k in enumerate(keys):
        np.testing.assert_allclose(k["rotation"], D @ R[i], atol=1e-9)
        np.testing.assert_allclose(k["position"], VISER_NERFSTUDIO_SCALE_RATIO * scale * (D @ C[i] + Dt),
                                   atol=1e-9)
        assert k["fov_override"] and k["fov"] == 50.0 and k["aspect"] == pytest.approx(640 / 480)
    n = len(d["camera_path"])
    np.testing.assert_allclose(cumsum, np.arange(n) * d["seconds"] / (n - 1), atol=1e-9)
    assert d["camsmooth"]["world"]["config"] == str(config)


def test_viewer_spline_through_the_keyframes_follows_the_path(tmp_path):
    """Loaded in the viewer, the keyframes rebuild (with its Kochanek-Bartels splines and
    PCHIP timing, at the tension it starts with and at 0) close to the written path."""
    splines = pytest.importorskip("splines", reason="the viewer's spline library (a dev dependency)")
    from scipy.interpolate import PchipInterpolator

    R, C = poses(12)
    config, _, scale = make_outputs(tmp_path, R, C)
    write_tum(tmp_path / "orbit.tum", R, C)
    out = tmp_path / "camera_path.json"
    assert main(["fit", str(tmp_path / "orbit.tum"), "-o", str(out), "--ns-config", str(config),
                 "--fov", "50", "--resolution", "640x480", "--frames", "111", "--end", "closed",
                 "--constant-speed", "position", "-q"]) == 0
    d = json.loads(out.read_text())
    assert d["is_cycle"] is True
    keys, cumsum = viewer_load_path(d)
    assert len(keys) == len(R)  # one lap: the closing key is the first one
    assert cumsum[-1] == pytest.approx(d["seconds"])
    frames = np.array([f["camera_to_world"] for f in d["camera_path"]]).reshape(-1, 4, 4)
    n = len(frames)
    video_t = np.arange(n) * d["seconds"] / n  # ns-render's frame times
    idx = np.arange(len(keys) + 1)
    x = np.concatenate([[-(cumsum[-1] - cumsum[-2])], cumsum, cumsum[-1:] + cumsum[1:2]])
    spline_t = np.clip(PchipInterpolator(x, np.concatenate([[-1], idx, [idx[-1] + 1]]))(video_t), 0, idx[-1])
    radius = 3.0 * scale * VISER_NERFSTUDIO_SCALE_RATIO
    # measured: 3.1 % of the radius at 0.5 (where the viewer's CameraPath.tension starts,
    # whatever its slider shows), 0.6 % at 0
    for tension, most in ((0.5, 0.04), (0.0, 0.01)):
        spline = splines.KochanekBartels([k["position"] for k in keys], tcb=(tension, 0, 0),
                                         endconditions="closed")
        miss = np.linalg.norm(spline.evaluate(spline_t) - frames[:, :3, 3] * VISER_NERFSTUDIO_SCALE_RATIO,
                              axis=1)
        assert miss.max() < most * radius, (tension, miss.max() / radius)


def test_the_config_is_read_whatever_key_names_the_data(tmp_path, monkeypatch):
    """Only the dataparser's data (no --data alias), a COLMAP dataparser without a
    transforms.json, and a relative data path found from the current folder."""
    R, C = poses(6)
    config, _, _ = make_outputs(tmp_path, R, C, datamanager_data="null")
    (tmp_path / "data" / "nerfstudio" / "poster").mkdir(parents=True)
    run = read_ns_config(config)
    assert run.data_key == "data"  # the top-level alias, before the dataparser's stale default
    assert run.data == tmp_path / "data" / "my scene" and run.transforms == run.data / "transforms.json"
    text = config.read_text().replace("data: &id001 !!python/object/apply:pathlib.PosixPath\n- data\n"
                                      "- my scene\n", "data: null\n")
    config.write_text(text)
    run = read_ns_config(config)
    assert run.data_key == "pipeline.datamanager.dataparser.data"
    assert run.data == tmp_path / "data" / "nerfstudio" / "poster" and run.transforms is None

    moved = tmp_path / "moved"  # a folder that no longer ends with outputs/<exp>/<method>/<stamp>
    moved.mkdir()
    for name in ("config.yml", "dataparser_transforms.json"):
        (moved / name).write_text((config.parent / name).read_text())
    monkeypatch.chdir(tmp_path)
    assert read_ns_config(moved / "config.yml").data == Path("data/nerfstudio/poster")
    assert read_ns_config(moved).config == moved / "config.yml"  # the folder is enough


@pytest.mark.parametrize("case, message", [
    ("missing", r"nope[/\\]config.yml: no such file"),
    ("binary", r"config.yml: not a text file"),
    ("no dataparser file", r"config.yml: no dataparser_transforms.json beside it"),
    ("no data key", r"config.yml: no 'data' key \(pipeline.datamanager.dataparser.data\)"),
    ("data null", r"config.yml:\d+: 'pipeline.datamanager.data' is null"),
    ("data elsewhere", r"config.yml:\d+: 'pipeline.datamanager.data' is gone[/\\]scene, which is not at"),
    ("not a path", r"config.yml:\d+: 'pipeline.datamanager.data' is not a path"),
    ("both", r"give --ns-config or the files it names"),
])
def test_broken_configs_are_one_line_naming_the_file_and_key(tmp_path, capsys, case, message):
    import re

    R, C = poses(6)
    config, _, _ = make_outputs(tmp_path, R, C)
    write_tum(tmp_path / "orbit.tum", R, C)
    text = config.read_text()
    extra: list[str] = []
    if case == "missing":
        config = tmp_path / "nope" / "config.yml"
    elif case == "binary":
        config.write_bytes(b"\xff\xfe\x00data: \x80\n")
    elif case == "no dataparser file":
        (config.parent / "dataparser_transforms.json").unlink()
    elif case == "no data key":
        config.write_text("\n".join(ln for ln in text.splitlines() if not ln.strip().startswith("data:")
                                    and not ln.strip().startswith("- ")))
    elif case == "data null":
        config.write_text(text.replace("data: *id001", "data: null").replace(
            "data: &id001 !!python/object/apply:pathlib.PosixPath\n- data\n- my scene\n", "data: null\n"))
        (tmp_path / "data" / "nerfstudio" / "poster").mkdir(parents=True)
        text = config.read_text()
        config.write_text(text.replace("      data: !!python/object/apply:pathlib.PosixPath\n      - data\n"
                                       "      - nerfstudio\n      - poster\n", "      data: null\n"))
    elif case == "data elsewhere":
        config.write_text(text.replace("data: *id001", "data: !!python/object/apply:pathlib.PosixPath\n"
                                       "    - gone\n    - scene"))
    elif case == "not a path":
        config.write_text(text.replace("data: *id001", "data: !!python/object:nerfstudio.Thing"))
    elif case == "both":
        extra = ["--dataparser-transforms", str(config.parent / "dataparser_transforms.json")]
    out = tmp_path / "camera_path.json"
    code = main(["fit", str(tmp_path / "orbit.tum"), "-o", str(out), "--ns-config", str(config),
                 "--fov", "50", "--resolution", "640x480", "-q", *extra])
    err = capsys.readouterr().err
    assert code != 0 and not out.exists()
    assert err.count("\n") == 1 and re.search(message, err), err
    if case not in ("both", "missing", "binary", "no dataparser file"):
        with pytest.raises(InputError):
            read_ns_config(config)


def test_key_times_are_where_the_retimed_samples_pass_the_keys():
    """The viewer's keys invert the re-timing: sampling with the same options at the keys'
    times lands on the keys."""
    import camsmooth

    R, C = poses(9)
    C = C * np.linspace(1.0, 2.0, 9)[:, None]  # uneven speed, so constant speed moves the keys
    q = Rotation.from_matrix(R).as_quat()[:, [3, 0, 1, 2]]
    path = camsmooth.fit(camsmooth.Trajectory(np.arange(9) * 0.5, q, C))
    for opts in ({"duration": 7.0, "constant_speed": "both", "ease": 0.2}, {"constant_speed": "position"},
                 {"ease": 0.3}, {}):
        keys = path.retimed_keys(path.retiming(**opts))
        at = path.sample(keys.times, **opts, exact=True)
        np.testing.assert_allclose(at.positions, path.keys.positions, atol=1e-6)
        if opts.get("constant_speed"):
            assert not np.allclose(keys.times, path.knots * (7.0 / 4.0 if "duration" in opts else 1.0))


def test_config_yml_tags_are_read_never_built(tmp_path):
    """The config is composed, not constructed: a tag that would run code stays a tag, and
    YAML that does not parse is one error naming the file and line."""
    from camsmooth.io.nerfstudio.config import YamlPath, YamlTag, config_values

    marker = tmp_path / "ran"
    text = ("!!python/object:nerfstudio.engine.trainer.TrainerConfig\n"
            f"hook: !!python/object/apply:os.system [\"touch {marker}\"]\n"
            "data: !!python/object/apply:pathlib.PosixPath [data, 'my scene']\n"
            "pipeline:\n  model: !!python/object:nerfstudio.models.Nerfacto\n    seed: 1\n")
    values = config_values(text, tmp_path / "config.yml")
    assert not marker.exists()
    assert values["hook"][0] == YamlTag("!!python/object/apply:os.system")
    assert values["data"] == (YamlPath(("data", "my scene")), 3)
    assert values["pipeline.model"][0] == "nerfstudio.models.Nerfacto"
    assert values["pipeline.model.seed"] == ("1", 6)
    with pytest.raises(InputError, match=r"config.yml:\d+: not valid YAML"):
        config_values("a: 1\nb: [unclosed\n", tmp_path / "config.yml")
