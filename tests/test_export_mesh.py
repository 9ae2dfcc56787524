"""Mesh export (trimesh re-loads every file) and the fit / export commands' file handling."""

import pickle

import numpy as np
import pytest
import scipy.sparse
import trimesh
from click.testing import CliRunner

from motionkit.body import SMPL_MALE_REST_JOINTS, load_skinning_model, lbs_vertices, safe_load_pickle, smpl_joints
from motionkit.export import load_smpl_params
from motionkit.export.mesh import skeleton_meshes
from motionkit.skeleton import T2M_PARENTS
from motionkit_cli.main import cli
from test_body_fit import smooth_smpl_motion
from test_body_model_files import synthetic_model

NUM_VERTICES = 300


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def message(result) -> str:
    """What the user reads: click's output, or the library error the entry point prints as one line."""
    return result.output + ("" if result.exception is None else str(result.exception))


@pytest.fixture
def model_file(tmp_path, rng):
    model = synthetic_model(rng, num_vertices=NUM_VERTICES)
    model["f"] = np.stack([np.arange(NUM_VERTICES - 2), np.arange(1, NUM_VERTICES - 1), np.arange(2, NUM_VERTICES)], 1)
    path = tmp_path / "SMPL_NEUTRAL.pkl"
    with open(path, "wb") as handle:
        pickle.dump({**model, "J_regressor": scipy.sparse.csc_matrix(model["J_regressor"])}, handle, protocol=2)
    return path


@pytest.fixture
def params_file(tmp_path, rng):
    poses = rng.normal(0, 0.3, (6, 72))
    trans = rng.normal(0, 0.5, (6, 3))
    path = tmp_path / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    with open(path, "wb") as handle:
        pickle.dump({"smpl_poses": poses, "smpl_trans": 2 * trans, "smpl_scaling": np.array([2.0])}, handle)
    return path


def test_body_mesh_sequence_and_glb_reload_with_the_model_vertex_count(tmp_path, model_file, params_file):
    for file_format in ("obj", "ply"):
        folder = tmp_path / file_format
        result = invoke("export", "mesh", params_file, folder, "--body-model", model_file, "--format", file_format)
        assert result.exit_code == 0, result.output
        files = sorted(folder.glob(f"*.{file_format}"))
        assert len(files) == 6
        params = load_smpl_params(params_file)
        expected, _ = lbs_vertices(load_skinning_model(model_file), params.poses, translation=params.translation)
        for frame, path in enumerate(files):
            mesh = trimesh.load(path, process=False)
            assert len(mesh.vertices) == NUM_VERTICES
            np.testing.assert_allclose(mesh.vertices, expected[frame], atol=1e-5)
    result = invoke("export", "mesh", params_file, tmp_path / "body.glb", "--body-model", model_file)
    assert result.exit_code == 0, result.output
    scene = trimesh.load(tmp_path / "body.glb")
    assert sorted(scene.graph.nodes_geometry) == [f"frame_{i:05d}" for i in range(6)]
    for node in scene.graph.nodes_geometry:
        _, geometry = scene.graph[node]
        assert len(scene.geometry[geometry].vertices) == NUM_VERTICES


def test_skeleton_glb_has_one_node_per_frame_at_the_joints(tmp_path, rng):
    joints = smooth_smpl_motion(rng, 5)
    np.save(tmp_path / "motion.npy", joints)
    result = invoke("export", "mesh", tmp_path / "motion.npy", tmp_path / "skeleton.glb")
    assert result.exit_code == 0, result.output
    scene = trimesh.load(tmp_path / "skeleton.glb")
    nodes = sorted(scene.graph.nodes_geometry)
    assert nodes == [f"frame_{i:05d}" for i in range(5)]
    vertices, _ = skeleton_meshes(joints)
    for frame, node in enumerate(nodes):
        transform, geometry = scene.graph[node]
        mesh = scene.geometry[geometry]
        assert len(mesh.vertices) == vertices.shape[1]
        # Every joint is inside its sphere: some vertex within the joint radius (+ float32).
        distance = np.linalg.norm(mesh.vertices[None] - joints[frame][:, None], axis=-1).min(axis=1)
        assert distance.max() < 0.0301
    assert scene.metadata.get("extras", {}).get("num_frames", 5) == 5


def test_skeleton_capsules_span_their_bones(rng):
    joints = smooth_smpl_motion(rng, 3)
    bone_radius, joint_radius = 0.01, 0.02
    vertices, _ = skeleton_meshes(joints, bone_radius=bone_radius, joint_radius=joint_radius)
    sphere_size = len(trimesh.creation.icosphere(subdivisions=1).vertices)
    capsule_size = (vertices.shape[1] - 22 * sphere_size) // 21
    spheres = vertices[:, : 22 * sphere_size].reshape(3, 22, sphere_size, 3)
    np.testing.assert_allclose(np.linalg.norm(spheres - joints[:, :, None], axis=-1), joint_radius, atol=1e-9)
    capsules = vertices[:, 22 * sphere_size :].reshape(3, 21, capsule_size, 3)
    start, end = joints[:, T2M_PARENTS[1:]], joints[:, 1:]
    # Closed form: every capsule vertex lies at bone_radius from its bone's segment.
    bone = end - start
    along = np.einsum("tbvc,tbc->tbv", capsules - start[:, :, None], bone) / (bone * bone).sum(-1)[..., None]
    nearest = start[:, :, None] + np.clip(along, 0, 1)[..., None] * bone[:, :, None]
    np.testing.assert_allclose(np.linalg.norm(capsules - nearest, axis=-1), bone_radius, atol=1e-9)
    assert along.min() < 0 and along.max() > 1  # rounded caps beyond both joints


def test_body_model_errors_name_the_file_and_the_expected_keys(tmp_path, rng, params_file):
    missing = tmp_path / "SMPL_MALE.pkl"
    result = invoke("export", "mesh", params_file, tmp_path / "a.glb", "--body-model", missing)
    assert result.exit_code == 1
    assert "SMPL_MALE.pkl" in message(result)
    assert "v_template, shapedirs, posedirs, J_regressor, weights" in message(result)
    model = synthetic_model(rng)
    del model["posedirs"]
    np.savez(tmp_path / "SMPLX_NEUTRAL.npz", **model)
    result = invoke("export", "mesh", params_file, tmp_path / "a.glb", "--body-model", tmp_path / "SMPLX_NEUTRAL.npz")
    assert result.exit_code == 1 and "SMPLX_NEUTRAL.npz lacks posedirs" in message(result)
    smplx_like = synthetic_model(rng, num_joints=55, num_betas=20)
    np.savez(tmp_path / "SMPLX_MALE.npz", **smplx_like)
    result = invoke("export", "mesh", params_file, tmp_path / "a.glb", "--body-model", tmp_path / "SMPLX_MALE.npz")
    assert result.exit_code == 1
    assert "SMPLX_MALE.npz has 55 joints but the poses have 24" in message(result)
    assert "J_regressor" in message(result)
    np.savez(tmp_path / "hand.npz", **synthetic_model(rng, num_joints=16))
    np.save(tmp_path / "motion.npy", smpl_joints(np.zeros((3, 72)))[:, :22])
    result = invoke("fit", "smpl", tmp_path / "motion.npy", tmp_path / "fit.npz", "--body-model", tmp_path / "hand.npz")
    assert result.exit_code == 1 and "hand.npz has 16 joints, expected an SMPL-family body" in message(result)
    result = invoke("fit", "smpl", tmp_path / "motion.npy", tmp_path / "fit.npz", "--body-model", tmp_path / "no.npz")
    assert result.exit_code == 1
    assert "no.npz" in message(result) and "v_template, shapedirs, J_regressor, kintree_table" in message(result)


def test_fit_command_writes_what_convert_aistpp_reads_back(tmp_path, aistpp_dir):
    data = safe_load_pickle(sorted((aistpp_dir / "motions").glob("*.pkl"))[1])
    joints60 = smpl_joints(data["smpl_poses"][:240], translation=data["smpl_trans"][:240] / data["smpl_scaling"])
    np.save(tmp_path / "dance.npy", joints60[::3, :22])
    root = tmp_path / "aist"
    result = invoke("fit", "smpl", tmp_path / "dance.npy", root / "motions" / "gJS_sBM_cAll_d03_mJS2_ch07.pkl")
    assert result.exit_code == 0, result.output
    assert "mean joint error" in result.output and "frames/s" in result.output
    fitted = safe_load_pickle(root / "motions" / "gJS_sBM_cAll_d03_mJS2_ch07.pkl")
    assert sorted(fitted) == ["smpl_poses", "smpl_scaling", "smpl_trans"]
    assert all(value.dtype == np.float64 for value in fitted.values())
    result = invoke("convert", "aist++", root, tmp_path / "out", "--no-audio", "-j", "1", "-q",
                    "--allow-empty-split")  # one fitted dance: no val / test
    assert result.exit_code == 0, result.output
    # The converter's 20 FPS joints (frames 0, 3, ...) of the 60 FPS fit are the input motion.
    converted = np.load(tmp_path / "out" / "joints60" / "gJS_sBM_cAll_d03_mJS2_ch07.npy")[::3, :22]
    assert np.abs(converted - joints60[::3, :22]).max() < 0.01
    result = invoke("fit", "smpl", tmp_path / "dance.npy", tmp_path / "dance.npz")
    assert result.exit_code == 0, result.output
    with np.load(tmp_path / "dance.npz", allow_pickle=False) as archive:
        assert archive["smpl_poses"].shape == (80, 72) and float(archive["fps"][0]) == 20.0


def test_outputs_are_never_written_through_links(tmp_path, rng):
    np.save(tmp_path / "motion.npy", smooth_smpl_motion(rng, 5))
    target = tmp_path / "theirs.glb"
    target.write_bytes(b"not ours")
    (tmp_path / "link.glb").symlink_to(target)
    result = invoke("export", "mesh", tmp_path / "motion.npy", tmp_path / "link.glb", "--overwrite")
    assert result.exit_code == 1 and "symbolic link" in result.output
    assert target.read_bytes() == b"not ours"
