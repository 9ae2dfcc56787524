"""Linear blend skinning against smplx (float64) and against motionkit's forward kinematics."""

import pickle

import numpy as np
import pytest
import scipy.sparse

from motionkit.body import load_body_model, smpl_joints
from motionkit.body.lbs import lbs_vertices, load_skinning_model
from motionkit.exceptions import MotionkitError
from test_body_model_files import synthetic_model

SMPL_VERTICES = 6890  # smplx picks extra keypoints from fixed SMPL vertex ids


def write_smpl_pkl(path, model):
    with open(path, "wb") as handle:
        pickle.dump({**model, "J_regressor": scipy.sparse.csc_matrix(model["J_regressor"])}, handle, protocol=2)
    return path


def random_weights(rng, num_vertices, num_joints):
    weights = rng.uniform(0, 1, (num_vertices, num_joints)) ** 8  # a few dominant joints per vertex
    return weights / weights.sum(axis=1, keepdims=True)


@pytest.fixture
def torch_one_thread():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield torch
    torch.set_num_threads(before)


@pytest.mark.smplx
@pytest.mark.slow  # importing torch and smplx: ~5 s
def test_lbs_vertices_match_smplx_in_float64(tmp_path, rng, torch_one_thread):
    smplx = pytest.importorskip("smplx")
    torch = torch_one_thread
    model = synthetic_model(rng, num_vertices=SMPL_VERTICES)
    model["weights"] = random_weights(rng, SMPL_VERTICES, 24)
    model["posedirs"] = rng.normal(0, 0.01, model["posedirs"].shape)
    path = write_smpl_pkl(tmp_path / "SMPL_MALE.pkl", model)
    num_frames = 5
    poses = rng.normal(0, 0.6, (num_frames, 72))
    transl = rng.normal(0, 1, (num_frames, 3))
    betas = rng.normal(0, 1, 10)
    body_model = smplx.SMPL(model_path=str(path), num_betas=10, batch_size=num_frames, dtype=torch.float64)
    with torch.no_grad():
        output = body_model(
            betas=torch.tensor(np.tile(betas, (num_frames, 1))),
            global_orient=torch.tensor(poses[:, :3]),
            body_pose=torch.tensor(poses[:, 3:]),
            transl=torch.tensor(transl),
        )
    vertices, joints = lbs_vertices(load_skinning_model(path), poses, betas=betas, translation=transl)
    assert np.abs(vertices - output.vertices.numpy()).max() < 1e-6
    assert np.abs(joints - output.joints[:, :24].numpy()).max() < 1e-6
    # The joints are motionkit's FK of the shaped rest joints.
    rest = load_body_model(path).rest_joints(betas)
    np.testing.assert_allclose(joints, smpl_joints(poses, translation=transl, rest_joints=rest), atol=1e-12)


def test_joints_regressed_from_the_posed_mesh_equal_fk_for_rigidly_bound_regressor_vertices(tmp_path, rng):
    # J_regressor . v equals the FK joint exactly when every vertex a joint is regressed
    # from is skinned to that joint alone and has no pose blend shape (closed form:
    # sum_v r_v (G (v - J) + p) = G (J - J) + p for convex r): the property SMPL's
    # regressor approximates on real meshes.
    model = synthetic_model(rng, num_vertices=400)
    model["weights"] = random_weights(rng, 400, 24)
    model["posedirs"] = rng.normal(0, 0.01, model["posedirs"].shape)
    # Disjoint regressor vertices (the helper may share a vertex between joints).
    model["J_regressor"] = np.kron(np.eye(24), np.full(6, 1 / 6))
    model["J_regressor"] = np.pad(model["J_regressor"], ((0, 0), (0, 400 - 144)))
    for joint in range(24):
        bound = model["J_regressor"][joint] > 0
        model["weights"][bound] = np.eye(24)[joint]
        model["posedirs"][bound] = 0.0
    path = tmp_path / "SMPL_NEUTRAL.npz"
    np.savez(path, **model)
    poses = rng.normal(0, 0.5, (7, 24, 3))
    transl = rng.normal(0, 1, (7, 3))
    betas = rng.normal(0, 1, 4)
    vertices, joints = lbs_vertices(load_skinning_model(path), poses, betas=betas, translation=transl)
    regressed = np.einsum("jv,tvc->tjc", model["J_regressor"], vertices)
    rest = load_body_model(path).rest_joints(betas)
    np.testing.assert_allclose(regressed, smpl_joints(poses, translation=transl, rest_joints=rest), atol=1e-12)
    # Zero pose, zero translation: the shaped template itself.
    rest_mesh, _ = lbs_vertices(load_skinning_model(path), np.zeros((1, 72)), betas=betas)
    np.testing.assert_allclose(rest_mesh[0], model["v_template"] + model["shapedirs"][:, :, :4] @ betas, atol=1e-12)


def test_skinning_model_errors_name_the_file_and_the_keys(tmp_path, rng):
    model = synthetic_model(rng)
    del model["weights"]
    path = tmp_path / "SMPL_FEMALE.npz"
    np.savez(path, **model)
    with pytest.raises(MotionkitError, match=r"SMPL_FEMALE\.npz lacks weights; skinning needs the keys v_template"):
        load_skinning_model(path)
    model = synthetic_model(rng)
    model["weights"] = model["weights"][:, :10]
    np.savez(path, **model)
    with pytest.raises(MotionkitError, match=r"weights has shape \(300, 10\), expected \(300, 24\)"):
        load_skinning_model(path)


@pytest.mark.smplx
@pytest.mark.slow  # importing torch and smplx
def test_lbs_vertices_match_smplx_on_a_synthetic_smplx_model(tmp_path, rng, torch_one_thread):
    smplx = pytest.importorskip("smplx")
    torch = torch_one_thread
    vertices, joints, betas_count = 10475, 55, 10  # smplx picks landmarks from fixed SMPL-X vertex ids
    model = synthetic_model(rng, num_joints=55, num_betas=2 * betas_count, num_vertices=vertices)
    model["weights"] = random_weights(rng, vertices, joints)
    model.update(
        hands_componentsl=np.eye(45), hands_componentsr=np.eye(45),
        hands_meanl=np.zeros(45), hands_meanr=np.zeros(45),
        lmk_faces_idx=np.arange(51), lmk_bary_coords=np.full((51, 3), 1 / 3),
        f=rng.integers(0, vertices, (200, 3)).astype(np.int64),
    )
    path = tmp_path / "SMPLX_NEUTRAL.npz"
    np.savez(path, **model)
    num_frames = 3
    poses = rng.normal(0, 0.4, (num_frames, 165))
    transl = rng.normal(0, 1, (num_frames, 3))
    betas = rng.normal(0, 1, betas_count)
    body_model = smplx.SMPLX(model_path=str(path), num_betas=betas_count, num_expression_coeffs=betas_count,
                             use_pca=False, batch_size=num_frames, flat_hand_mean=True, dtype=torch.float64)
    as_tensor = lambda array: torch.tensor(np.asarray(array), dtype=torch.float64)  # noqa: E731
    with torch.no_grad():
        output = body_model(
            betas=as_tensor(np.tile(betas, (num_frames, 1))), expression=as_tensor(np.zeros((num_frames, 10))),
            global_orient=as_tensor(poses[:, :3]), body_pose=as_tensor(poses[:, 3:66]),
            jaw_pose=as_tensor(poses[:, 66:69]), leye_pose=as_tensor(poses[:, 69:72]),
            reye_pose=as_tensor(poses[:, 72:75]), left_hand_pose=as_tensor(poses[:, 75:120]),
            right_hand_pose=as_tensor(poses[:, 120:165]), transl=as_tensor(transl),
        )
    ours, _ = lbs_vertices(load_skinning_model(path), poses, betas=betas, translation=transl)
    assert np.abs(ours - output.vertices.numpy()).max() < 1e-6
