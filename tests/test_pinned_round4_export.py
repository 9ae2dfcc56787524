"""Pinned structure of the BVH and mesh exports (issue 25).

BVH: the file layout of the BVH format (one ROOT with 6 channels, JOINTs with 3, one tab of
indentation per tree level, an ``End Site`` at every leaf) checked against the SMPL tree built
here from ``T2M_PARENTS``, offsets from the rest joints subtracted in float64, and every refusal's
message.  Meshes: the geometry trimesh reads back (a sphere of ``joint_radius`` around every
joint, a capsule of ``bone_radius`` around every bone, outward faces), the file names and the
glTF node / geometry names and extras the module documents.
"""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest

from motionkit import ParameterError
from motionkit.body import SMPL_MALE_REST_JOINTS
from motionkit.exceptions import MissingDependencyError
from motionkit.export.bvh import bvh_text, write_bvh
from motionkit.skeleton import HML_JOINT_NAMES, T2M_PARENTS

trimesh = pytest.importorskip("trimesh")

from motionkit.export.mesh import skeleton_meshes, write_glb, write_mesh_sequence  # noqa: E402

PARENTS = [int(p) for p in T2M_PARENTS[:22]]
CHILDREN = {j: [c for c in range(1, 22) if PARENTS[c] == j] for j in range(22)}
LEAVES = [j for j in range(22) if not CHILDREN[j]]


def _depth(joint: int) -> int:
    return 0 if PARENTS[joint] < 0 else 1 + _depth(PARENTS[joint])


def _bvh(frames: int = 2, fps: float = 30.0, rest=SMPL_MALE_REST_JOINTS, **arrays) -> list:
    poses = arrays.get("poses", np.zeros((frames, 22, 3)))
    translation = arrays.get("translation", np.zeros((frames, 3)))
    return bvh_text(poses, translation, rest, fps).splitlines()


def test_bvh_hierarchy_follows_the_smpl_tree():
    lines = _bvh()
    rest = np.asarray(SMPL_MALE_REST_JOINTS, dtype=np.float64)
    assert lines[0] == "HIERARCHY" and lines[1] == "ROOT pelvis" and lines[2] == "{"
    assert lines[3] == "\tOFFSET 0.000000 0.000000 0.000000"
    assert lines[4] == "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
    joint_lines = [(i, line) for i, line in enumerate(lines) if re.match(r"^\t*(ROOT|JOINT) ", line)]
    assert [line.split()[-1] for _, line in joint_lines] == [HML_JOINT_NAMES[j] for j in _depth_first()]
    for index, line in joint_lines:
        joint = HML_JOINT_NAMES.index(line.split()[-1])
        pad = "\t" * _depth(joint)
        assert line == pad + ("ROOT " if joint == 0 else "JOINT ") + HML_JOINT_NAMES[joint]
        offset = np.zeros(3) if joint == 0 else rest[joint] - rest[PARENTS[joint]]
        assert lines[index + 1] == pad + "{"
        assert lines[index + 2] == pad + "\tOFFSET " + " ".join(f"{x:.6f}" for x in offset)
        channels = "6 Xposition Yposition Zposition" if joint == 0 else "3"
        assert lines[index + 3] == f"{pad}\tCHANNELS {channels} Zrotation Yrotation Xrotation"
        if joint in LEAVES:  # the bone continued by half its length
            tip = 0.5 * offset
            assert lines[index + 4: index + 8] == [pad + "\tEnd Site", pad + "\t{",
                                                   pad + "\t\tOFFSET " + " ".join(f"{x:.6f}" for x in tip),
                                                   pad + "\t}"]
            assert lines[index + 8] == pad + "}"
    assert sum(line.strip() == "End Site" for line in lines) == len(LEAVES) == 5
    assert sum(line.lstrip("\t").startswith("JOINT ") for line in lines) == 21
    motion = lines.index("MOTION")
    assert lines[motion - 1] == "}" and lines[motion + 1:motion + 3] == ["Frames: 2", "Frame Time: 0.03333333"]


def _depth_first(joint: int = 0) -> list:
    return [joint] + [j for child in CHILDREN[joint] for j in _depth_first(child)]


def test_bvh_motion_rows_print_six_decimals():
    translation = np.array([[1.5, -0.25, 1e-7], [0.0, 2.0, 3.0]])
    lines = _bvh(translation=translation)
    rows = lines[lines.index("Frame Time: 0.03333333") + 1:]
    assert len(rows) == 2 and all(len(row.split()) == 3 + 3 * 22 for row in rows)
    assert all(re.fullmatch(r"-?\d+\.\d{6}", token) for row in rows for token in row.split())
    root = np.asarray(SMPL_MALE_REST_JOINTS[0], dtype=np.float64)
    assert rows[0].split()[:3] == [f"{x:.6f}" for x in translation[0] + root]


def test_bvh_offsets_are_float64_differences_of_float32_rest_joints():
    rest = np.array(SMPL_MALE_REST_JOINTS, dtype=np.float32)
    # Both are float32 numbers; their exact difference 1.1916144937... prints 1.191614, while a
    # float32 subtraction would round it to 1.1916150 first.
    rest[0, 0], rest[1, 0] = np.float32(0.12650646269321442), np.float32(1.3181209564208984)
    lines = _bvh(rest=rest)
    index = lines.index("\tJOINT left_hip")
    assert lines[index + 2].split()[1] == "1.191614"


@pytest.mark.parametrize("layout", ["flat66", "flat72", "joints24", "joints70"])
def test_bvh_accepts_every_documented_pose_layout(layout):
    rng = np.random.default_rng(3)
    poses22 = rng.normal(0, 0.3, (2, 22, 3))
    extra = rng.normal(0, 0.3, (2, 48, 3))
    poses = {"flat66": poses22.reshape(2, 66), "flat72": np.concatenate([poses22, extra[:, :2]], 1).reshape(2, 72),
             "joints24": np.concatenate([poses22, extra[:, :2]], 1), "joints70": np.concatenate([poses22, extra], 1)}
    assert _bvh(poses=poses[layout]) == _bvh(poses=poses22)


@pytest.mark.parametrize(("arrays", "fps", "message"), [
    ({"poses": np.zeros((2, 65))}, 30.0, "poses must have shape (T, 22, 3) or (T, 66+) axis-angle, got (2, 65)"),
    ({"poses": np.zeros((2, 3))}, 30.0, "poses must have shape (T, 22, 3) or (T, 66+) axis-angle, got (2, 3)"),
    ({"poses": np.zeros((2, 21, 3))}, 30.0, "poses must have shape (T, 22, 3) or (T, 66+) axis-angle, got (2, 21, 3)"),
    ({"translation": np.zeros((3, 3))}, 30.0,
     "translation must be (2, 3) and rest_joints (22, 3), got (3, 3) and (22, 3)"),
    ({"translation": np.zeros((2, 2))}, 30.0,
     "translation must be (2, 3) and rest_joints (22, 3), got (2, 2) and (22, 3)"),
    ({"translation": np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 0.0]])}, 30.0,
     "poses / translation must be finite"),
    ({"poses": np.full((2, 22, 3), np.inf)}, 30.0, "poses / translation must be finite"),
    ({}, 0.0, "fps must be a positive number, got 0.0"),
    ({}, float("nan"), "fps must be a positive number, got nan"),
])
def test_bvh_refusals(arrays, fps, message):
    with pytest.raises(ParameterError) as error:
        _bvh(fps=fps, **arrays)
    assert str(error.value) == message


@pytest.mark.parametrize(("arrays", "message"), [
    ({"poses": np.full((2, 22, 3), "a")}, "poses must be a numeric array, got dtype <U1"),
    ({"translation": np.array([[{}] * 3] * 2, dtype=object)}, "translation must be a numeric array, got dtype object"),
    ({"rest": np.full((24, 3), "x")}, "rest_joints must be a numeric array, got dtype <U1"),
    ({"poses": np.zeros((0, 22, 3)), "translation": np.zeros((0, 3))}, "poses have no frames"),
])
def test_bvh_names_the_array_it_refuses(arrays, message):
    # Each array named as the caller passed it (the message is all a CLI user sees).
    others = {name: value for name, value in arrays.items() if name != "rest"}  # the parameters are shared
    with pytest.raises(ParameterError) as error:
        _bvh(rest=arrays.get("rest", SMPL_MALE_REST_JOINTS), **others)
    assert str(error.value) == message


def test_bvh_of_a_slow_frame_rate_and_a_short_rest_skeleton_is_refused():
    assert "Frame Time: 2.00000000" in _bvh(fps=0.5)
    with pytest.raises(ParameterError, match=r"got \(2, 3\) and \(21, 3\)$"):
        _bvh(rest=SMPL_MALE_REST_JOINTS[:21])


def test_write_bvh_writes_the_text(tmp_path):
    write_bvh(tmp_path / "a.bvh", np.zeros((2, 66)), np.zeros((2, 3)), SMPL_MALE_REST_JOINTS, 20.0)
    assert (tmp_path / "a.bvh").read_text(encoding="ascii").splitlines() == _bvh(fps=20.0)


# -- meshes ------------------------------------------------------------------------------------

def _t_pose() -> np.ndarray:
    """Two frames of the rest skeleton: its arms lie along x and its spine along y."""
    rest = np.asarray(SMPL_MALE_REST_JOINTS[:22], dtype=np.float64)
    return np.stack([rest, rest + [0.3, 0.0, -0.2]])


def _distance_to_segment(points, a, b):
    ab = b - a
    t = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def test_skeleton_meshes_put_a_sphere_on_every_joint_and_a_capsule_on_every_bone():
    joints = _t_pose().astype(np.float32)
    vertices, faces = skeleton_meshes(joints, bone_radius=0.025, joint_radius=0.04)
    joints = joints.astype(np.float64)  # the positions the meshes are built from (float32 input widened)
    # The parts are trimesh's own (their vertex counts depend on its version: a capsule of
    # count [8, 8] has 50 vertices in trimesh 4.0, 66 in 5.x).
    sphere = trimesh.creation.icosphere(subdivisions=1)  # 42 vertices, 80 faces
    capsule = trimesh.creation.capsule(height=1.0, radius=1.0, count=[8, 8])
    ns, nc = len(sphere.vertices), len(capsule.vertices)
    assert (ns, len(sphere.faces)) == (42, 80)
    assert vertices.shape == (2, 22 * ns + 21 * nc, 3) and vertices.dtype == np.float64
    assert faces.shape == (22 * len(sphere.faces) + 21 * len(capsule.faces), 3)
    assert np.all(np.isfinite(vertices))
    for frame in range(2):
        for joint in range(22):
            block = slice(joint * ns, (joint + 1) * ns)
            np.testing.assert_allclose(np.linalg.norm(vertices[frame, block] - joints[frame, joint], axis=1), 0.04)
            part = trimesh.Trimesh(vertices[frame, block], faces[joint * 80:(joint + 1) * 80] - joint * ns,
                                   process=False)
            assert part.volume > 0  # faces wind outwards
        for bone, child in enumerate(range(1, 22)):
            first = 22 * ns + bone * nc
            points = vertices[frame, first:first + nc]
            parent_position, child_position = joints[frame, PARENTS[child]], joints[frame, child]
            distance = _distance_to_segment(points, parent_position, child_position)
            np.testing.assert_allclose(distance, 0.025, atol=1e-9)
            axis = child_position - parent_position
            along = (points - parent_position) @ axis / np.linalg.norm(axis)
            assert along.min() == pytest.approx(-0.025) and along.max() == pytest.approx(np.linalg.norm(axis) + 0.025)
            rows = slice(22 * 80 + bone * len(capsule.faces), 22 * 80 + (bone + 1) * len(capsule.faces))
            assert faces[rows].min() == first and faces[rows].max() == first + nc - 1
            assert trimesh.Trimesh(points, faces[rows] - first, process=False).volume > 0


def test_skeleton_mesh_defaults_and_inputs():
    joints = _t_pose()[:1]
    vertices, _ = skeleton_meshes(np.concatenate([joints, np.zeros((1, 2, 3))], axis=1))  # 24 joints: first 22
    np.testing.assert_allclose(np.linalg.norm(vertices[0, :42] - joints[0, 0], axis=1), 0.03)
    first, nc = 22 * 42, len(trimesh.creation.capsule(height=1.0, radius=1.0, count=[8, 8]).vertices)
    distance = _distance_to_segment(vertices[0, first:first + nc], joints[0, 0], joints[0, 1])
    np.testing.assert_allclose(distance, 0.02, atol=1e-9)
    with pytest.raises(ParameterError, match=r"^joints must have at least 22 joints, got shape \(1, 21, 3\)$"):
        skeleton_meshes(joints[:, :21])


def test_mesh_sequence_files_reload_with_their_vertices_and_faces(tmp_path):
    vertices = np.random.default_rng(1).normal(size=(3, 5, 3))
    vertices[:, 4] = vertices[:, 3]  # a duplicate vertex and ...
    faces = np.array([[0, 1, 2], [0, 2, 3]])  # ... vertex 4 in no face: trimesh's processing would drop both
    paths = write_mesh_sequence(tmp_path, "clip", vertices, faces)
    assert paths == [tmp_path / f"clip_{i:05d}.obj" for i in range(3)]
    for frame, path in enumerate(paths):
        # Read as text: trimesh's own OBJ reader drops unreferenced vertices.
        lines = [line.split() for line in path.read_text().splitlines()]
        written = np.array([[float(x) for x in line[1:4]] for line in lines if line and line[0] == "v"])
        written_faces = np.array([[int(x.split("/")[0]) - 1 for x in line[1:4]] for line in lines if line and line[0] == "f"])
        np.testing.assert_allclose(written, vertices[frame], atol=1e-6)
        np.testing.assert_array_equal(written_faces, faces)
    ply = write_mesh_sequence(tmp_path / "ply", "x", vertices[:1], faces, file_format="ply")
    assert ply == [tmp_path / "ply" / "x_00000.ply"]
    mesh = trimesh.load(ply[0], process=False)
    np.testing.assert_allclose(mesh.vertices, vertices[0], atol=1e-6)
    np.testing.assert_array_equal(mesh.faces, faces)
    with pytest.raises(ParameterError) as error:
        write_mesh_sequence(tmp_path, "x", vertices, faces, file_format="stl")
    assert str(error.value) == "file_format must be 'obj' or 'ply', got 'stl'"


def test_glb_nodes_geometries_and_extras(tmp_path):
    vertices = np.random.default_rng(2).normal(size=(3, 5, 3))
    vertices[:, 4] = vertices[:, 3]
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    write_glb(tmp_path / "m.glb", vertices, faces, fps=29.97)
    scene = trimesh.load(tmp_path / "m.glb", process=False)
    assert scene.metadata["extras"] == {"fps": 29.97, "num_frames": 3}
    assert sorted(scene.geometry) == ["mesh_00000", "mesh_00001", "mesh_00002"]
    assert sorted(scene.graph.nodes_geometry) == ["frame_00000", "frame_00001", "frame_00002"]
    for frame in range(3):
        node = f"frame_{frame:05d}"
        assert scene.graph[node][1] == f"mesh_{frame:05d}"
        mesh = scene.geometry[f"mesh_{frame:05d}"]
        np.testing.assert_allclose(mesh.vertices, vertices[frame], atol=1e-6)
        np.testing.assert_array_equal(mesh.faces, faces)


def test_mesh_export_without_trimesh_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "trimesh", None)  # "import trimesh" now raises ImportError
    with pytest.raises(MissingDependencyError) as error:
        skeleton_meshes(_t_pose())
    assert str(error.value) == "mesh export needs trimesh: pip install trimesh"


def test_body_meshes_are_the_skinned_vertices_of_the_given_shape(tmp_path):
    import pickle

    from motionkit.body import lbs_vertices, load_skinning_model
    from motionkit.export.mesh import body_meshes
    from test_body_model_files import synthetic_model

    rng = np.random.default_rng(4)
    with open(tmp_path / "SMPL_NEUTRAL.pkl", "wb") as handle:
        pickle.dump(synthetic_model(rng, num_vertices=60), handle, protocol=2)
    model = load_skinning_model(tmp_path / "SMPL_NEUTRAL.pkl")
    poses, betas, translation = rng.normal(0, 0.3, (2, 72)), rng.normal(0, 1.0, 10), rng.normal(0, 0.5, (2, 3))
    vertices, faces = body_meshes(model, poses, betas=betas, translation=translation)
    expected, _ = lbs_vertices(model, poses, betas=betas, translation=translation)
    np.testing.assert_array_equal(vertices, expected)
    assert not np.allclose(vertices, lbs_vertices(model, poses, translation=translation)[0])  # the shape acts
    np.testing.assert_array_equal(faces, model.faces)
