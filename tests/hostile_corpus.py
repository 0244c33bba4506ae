"""A small corpus of hostile inputs, made on demand: ``write_corpus(folder)`` -> {name: path}.

Each file is something a careful (or unlucky) user hands camsmooth: truncated, mislabelled,
binary, absurd numbers, wrong shapes. The tests run every one through the commands and
expect one line and a non-zero exit, or a clean result, never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

EYE4 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
GOOD_TUM = "".join(f"{1305031102.1 + i / 30:.6f} {i * 0.01} 0 1 0 0 0 1\n" for i in range(40))


def write_corpus(folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    cases: dict[str, str | bytes] = {
        "empty.tum": "",
        "comments.tum": "# only\n# comments\n",
        "seven_fields.tum": "0 0 0 0 0 0 1\n",
        "nan.tum": GOOD_TUM.replace(" 1\n", " nan\n", 1),
        "inf_time.tum": "inf 0 0 0 0 0 0 1\n" + GOOD_TUM,
        "huge_number.tum": GOOD_TUM.replace("0 1 0", "9" * 400 + " 1 0", 1),
        "zero_quaternion.tum": GOOD_TUM.replace(" 0 0 0 1\n", " 0 0 0 0\n", 1),
        "binary.tum": bytes(range(256)) * 4,
        "latin1.tum": "0 0 0 0 0 0 0 1 # caf\xe9\n".encode("latin-1"),
        "one_pose.tum": GOOD_TUM.splitlines()[0] + "\n",
        "all_duplicates.tum": GOOD_TUM.splitlines()[0] + "\n" + GOOD_TUM.splitlines()[0] + "\n",
        "bad.csv": "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w []\n1,2,3,4,5\n",
        "leica.csv": "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m]\n1403636579758555392,1,2,3\n",
        "kitti_11.txt": "1 0 0 0 0 1 0 0 0 0 1\n",
        "kitti_reflection.txt": "-1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n",
        "deep.json": "[" * 50_000 + "]" * 50_000,
        "not_json.json": "{not json",
        "scalar.json": "3",
        "wrong_types.json": json.dumps({"format": "camsmooth-trajectory", "version": 1,
                                        "poses": [{"t": "zero", "q": [1, 0, 0, 0], "p": [0, 0, 0]}]}),
        "ragged_path.json": json.dumps({"camera_path": [{"camera_to_world": [1, 2, 3], "fov": 50}],
                                        "render_width": 640, "render_height": 480}),
        "zero_angle_transforms.json": json.dumps({"camera_angle_x": 0, "frames": [
            {"file_path": "a.png", "transform_matrix": EYE4}] * 3}),
        "nan_matrix_cams.json": json.dumps([{"file_path": "a.png", "transform": [[float("nan")] * 4] * 3}]),
        "unknown.xyz": "1 2 3\n",
        # scene points, intrinsics and tag layouts (preview --points, detect, synth --layout)
        "huge_count.ply": "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\n"
                          "property float y\nproperty float z\nend_header\n0 0 0\n",
        "truncated.ply": "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n" + "\0" * 17,
        "not_a_ply.ply": bytes(range(256)),
        "nan_focal.json": json.dumps({"camera_matrix": [[float("nan"), 0, 320], [0, 500, 240], [0, 0, 1]],
                                      "distortion_coefficients": [0, 0, 0, 0], "width": 640, "height": 480}),
        "ragged_matrix.yaml": "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
                              "   dt: d\n   data: [ 500., 0., 320. ]\n",
        "colmap_cameras.txt": "1 PINHOLE 640 480 500\n",
        "grid_layout.json": json.dumps({"grid_board": {"markers_x": 100000, "markers_y": 100000,
                                                       "marker_length": 0.1}}),
        "layout_strings.json": json.dumps({"tags": [{"ID": "seven", "pose": "here"}]}),
        "layout_nan.json": json.dumps({"tags": [{"ID": 1, "size": float("nan"),
                                                 "pose": {"translation": {"x": 0, "y": 0, "z": 0}}}]}),
        "folder_model": "",  # an empty folder (no COLMAP model in it)
    }
    paths = {}
    for name, content in cases.items():
        p = folder / name
        if name == "folder_model":
            p.mkdir(exist_ok=True)
        elif isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")
        paths[name] = p
    return paths
