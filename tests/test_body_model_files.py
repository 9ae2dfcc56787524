"""SMPL-family model files without chumpy: restricted unpickling, rest joints, smplx cross-check."""

import pickle
import sys
import types

import numpy as np
import pytest
import scipy.sparse

from motionkit.body import (
    SMPL_PARENTS_24,
    UnsafePickleError,
    load_body_model,
    safe_load_pickle,
    smpl_joints,
)
from motionkit.exceptions import MotionkitError

NUM_VERTICES = 300


def synthetic_model(rng, num_joints=24, num_betas=10, num_vertices=NUM_VERTICES):
    """Random template / shape space / sparse regressor in the official SMPL layout."""
    NUM_VERTICES = num_vertices
    v_template = rng.normal(0, 0.3, (NUM_VERTICES, 3))
    shapedirs = rng.normal(0, 0.01, (NUM_VERTICES, 3, num_betas))
    regressor = np.zeros((num_joints, NUM_VERTICES))
    for joint in range(num_joints):  # each joint: a convex mix of a few vertices
        chosen = rng.choice(NUM_VERTICES, 6, replace=False)
        weights = rng.uniform(0.1, 1.0, 6)
        regressor[joint, chosen] = weights / weights.sum()
    parents = np.array(list(SMPL_PARENTS_24) + [15] * (num_joints - 24))[:num_joints]
    kintree = np.stack([np.where(parents < 0, 4294967295, parents), np.arange(num_joints)]).astype(np.int64)
    return {
        "v_template": v_template,
        "shapedirs": shapedirs,
        "J_regressor": regressor,
        "kintree_table": kintree,
        "posedirs": rng.normal(0, 0.001, (NUM_VERTICES, 3, 9 * (num_joints - 1))),
        "weights": np.full((NUM_VERTICES, num_joints), 1.0 / num_joints),
        "f": rng.integers(0, NUM_VERTICES, (100, 3)).astype(np.int64),
    }


def expected_rest_joints(model, betas):
    """Closed form J = J_regressor @ (v_template + shapedirs . betas)."""
    v_shaped = model["v_template"] + model["shapedirs"][:, :, : len(betas)] @ betas
    return model["J_regressor"] @ v_shaped


def write_official_style_pkl(path, model, protocol=2):
    """Pickle like the official SMPL files: chumpy ``Ch`` objects and a scipy.sparse regressor.

    chumpy is not installed (and never needed): a stand-in module named
    ``chumpy.ch`` is registered only while pickling, so the file references
    ``chumpy.ch.Ch`` exactly as the downloads do.
    """
    chumpy = types.ModuleType("chumpy")
    chumpy_ch = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x):
            self.x = x

        def __getstate__(self):
            return {"x": self.x, "_dirty_vars": set()}

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    chumpy_ch.Ch = Ch
    chumpy.ch = chumpy_ch
    sys.modules["chumpy"], sys.modules["chumpy.ch"] = chumpy, chumpy_ch
    try:
        data = dict(model)
        data["shapedirs"] = Ch(model["shapedirs"])
        data["v_template"] = Ch(model["v_template"])
        data["J_regressor"] = scipy.sparse.csc_matrix(model["J_regressor"])
        data["bs_style"] = "lbs"
        with open(path, "wb") as handle:
            pickle.dump(data, handle, protocol=protocol)
    finally:
        del sys.modules["chumpy"], sys.modules["chumpy.ch"]


@pytest.mark.parametrize("protocol", [0, 2])
def test_official_style_pkl_loads_without_chumpy(tmp_path, rng, protocol):
    model = synthetic_model(rng)
    path = tmp_path / "SMPL_MALE.pkl"
    write_official_style_pkl(path, model, protocol=protocol)
    assert "chumpy" not in sys.modules
    body = load_body_model(path)
    assert body.model_type == "smpl" and body.num_joints == 24 and body.num_shape_coeffs == 10
    np.testing.assert_array_equal(body.parents, SMPL_PARENTS_24)
    betas = rng.normal(0, 1, 10)
    np.testing.assert_allclose(body.rest_joints(betas), expected_rest_joints(model, betas), atol=1e-12)
    np.testing.assert_allclose(body.rest_joints(), model["J_regressor"] @ model["v_template"], atol=1e-12)
    # Fewer betas than the model has: the others are zero.
    np.testing.assert_allclose(body.rest_joints(betas[:3]), expected_rest_joints(model, betas[:3]), atol=1e-12)
    assert len(body.sha256) == 64


def test_npz_model_file_smplx_layout(tmp_path, rng):
    # SMPL-X 2020 files: 300 shape then 100 expression directions.
    model = synthetic_model(rng, num_joints=55, num_betas=400)
    path = tmp_path / "SMPLX_NEUTRAL_2020.npz"
    np.savez(path, **model)
    body = load_body_model(path)
    assert body.model_type == "smplx" and body.num_joints == 55 and body.num_shape_coeffs == 300
    betas = rng.normal(0, 1, 300)
    np.testing.assert_allclose(body.rest_joints(betas), expected_rest_joints(model, betas), atol=1e-12)
    # Older files (10 shape + 10 expression): 300 non-zero betas are refused, not mixed with expressions.
    old = synthetic_model(rng, num_joints=55, num_betas=20)
    np.savez(tmp_path / "SMPLX_NEUTRAL.npz", **old)
    body = load_body_model(tmp_path / "SMPLX_NEUTRAL.npz")
    assert body.num_shape_coeffs == 10
    with pytest.raises(ValueError, match="only 10 shape directions"):
        body.rest_joints(betas)
    np.testing.assert_allclose(body.rest_joints(betas[:10]), expected_rest_joints(old, betas[:10]), atol=1e-12)


def test_npz_with_object_arrays_is_read_by_the_restricted_unpickler(tmp_path, rng):
    model = synthetic_model(rng)
    sparse = np.empty((), dtype=object)
    sparse[()] = scipy.sparse.csr_matrix(model["J_regressor"])
    path = tmp_path / "SMPL_NEUTRAL.npz"
    np.savez(path, **{**model, "J_regressor": sparse})
    body = load_body_model(path)
    np.testing.assert_allclose(body.rest_joints(), model["J_regressor"] @ model["v_template"], atol=1e-12)


class _Exploit:
    def __init__(self, target):
        self.target = target

    def __reduce__(self):
        import os

        return (os.system, (f"touch {self.target}",))


def test_a_pickle_that_runs_code_is_refused_and_nothing_runs(tmp_path):
    sentinel = tmp_path / "pwned"
    payload = pickle.dumps({"smpl_poses": _Exploit(sentinel)})
    with pytest.raises(UnsafePickleError, match="system"):
        safe_load_pickle(payload)
    assert not sentinel.exists()
    for name in ("builtins.eval", "subprocess.Popen"):
        module, attr = name.split(".")
        crafted = f"c{module}\n{attr}\n(S'1'\ntR.".encode()
        with pytest.raises(UnsafePickleError):
            safe_load_pickle(crafted)


def test_plain_numpy_pickles_round_trip(rng):
    data = {"a": rng.normal(size=(4, 3)).astype(np.float32), "b": np.arange(5), "c": 1.5, "d": [1, "x"]}
    for protocol in (2, 4, 5):
        loaded = safe_load_pickle(pickle.dumps(data, protocol=protocol))
        np.testing.assert_array_equal(loaded["a"], data["a"])
        np.testing.assert_array_equal(loaded["b"], data["b"])
        assert loaded["c"] == 1.5 and loaded["d"] == [1, "x"]


def test_model_file_errors_are_clear(tmp_path, rng):
    with pytest.raises(MotionkitError, match="not found"):
        load_body_model(tmp_path / "missing.pkl")
    broken = tmp_path / "broken.pkl"
    broken.write_bytes(b"\x80\x02not a pickle")
    with pytest.raises(MotionkitError, match="cannot read"):
        load_body_model(broken)
    model = synthetic_model(rng)
    del model["J_regressor"]
    incomplete = tmp_path / "incomplete.npz"
    np.savez(incomplete, **model)
    with pytest.raises(MotionkitError, match="J_regressor"):
        load_body_model(incomplete)


@pytest.mark.smplx
def test_fk_matches_smplx_on_a_synthetic_smpl_model(tmp_path, rng):
    smplx = pytest.importorskip("smplx")
    torch = pytest.importorskip("torch")
    # smplx picks extra keypoints from fixed SMPL vertex ids, so the mesh needs 6890 vertices.
    model = synthetic_model(rng, num_vertices=6890)
    path = tmp_path / "SMPL_MALE.pkl"
    with open(path, "wb") as handle:
        pickle.dump({**model, "J_regressor": scipy.sparse.csc_matrix(model["J_regressor"])}, handle, protocol=2)
    num_frames = 6
    poses = rng.normal(0, 0.5, (num_frames, 72))
    transl = rng.normal(0, 1, (num_frames, 3))
    betas = rng.normal(0, 1, 10)
    body_model = smplx.SMPL(model_path=str(path), num_betas=10, batch_size=num_frames)
    with torch.no_grad():
        output = body_model(
            betas=torch.tensor(np.tile(betas, (num_frames, 1)), dtype=torch.float64).float(),
            global_orient=torch.tensor(poses[:, :3]).float(),
            body_pose=torch.tensor(poses[:, 3:]).float(),
            transl=torch.tensor(transl).float(),
        )
    expected = output.joints[:, :24].double().numpy()
    rest = load_body_model(path).rest_joints(betas)
    ours = smpl_joints(poses, translation=transl, rest_joints=rest)
    # smplx runs in float32.
    np.testing.assert_allclose(ours, expected, atol=2e-5)


@pytest.mark.smplx
def test_smplx_body_joints_match_smplx_on_a_synthetic_smplx_model(tmp_path, rng):
    smplx = pytest.importorskip("smplx")
    torch = pytest.importorskip("torch")
    from motionkit.body import smplx_body_joints

    # smplx picks extra keypoints from fixed SMPL-X vertex ids: 10475 vertices.
    vertices, joints, betas_count = 10475, 55, 10
    model = synthetic_model(rng, num_joints=55, num_betas=2 * betas_count, num_vertices=vertices)
    model["posedirs"] = np.zeros((vertices, 3, 9 * (joints - 1)))  # pose blend shapes move no joint
    model.update(
        hands_componentsl=np.eye(45), hands_componentsr=np.eye(45),
        hands_meanl=np.zeros(45), hands_meanr=np.zeros(45),
        lmk_faces_idx=np.arange(51), lmk_bary_coords=np.full((51, 3), 1 / 3),
        f=rng.integers(0, vertices, (200, 3)).astype(np.int64),
    )
    path = tmp_path / "SMPLX_NEUTRAL.npz"
    np.savez_compressed(path, **model)
    num_frames = 5
    poses = rng.normal(0, 0.4, (num_frames, 165))
    transl = rng.normal(0, 1, (num_frames, 3))
    betas = rng.normal(0, 1, betas_count)
    body_model = smplx.SMPLX(model_path=str(path), num_betas=betas_count, num_expression_coeffs=betas_count,
                             use_pca=False, batch_size=num_frames, flat_hand_mean=True)
    as_tensor = lambda array: torch.tensor(np.asarray(array), dtype=torch.float32)  # noqa: E731
    with torch.no_grad():
        output = body_model(
            betas=as_tensor(np.tile(betas, (num_frames, 1))),
            expression=as_tensor(np.zeros((num_frames, betas_count))),
            global_orient=as_tensor(poses[:, :3]), body_pose=as_tensor(poses[:, 3:66]),
            jaw_pose=as_tensor(poses[:, 66:69]), leye_pose=as_tensor(poses[:, 69:72]),
            reye_pose=as_tensor(poses[:, 72:75]), left_hand_pose=as_tensor(poses[:, 75:120]),
            right_hand_pose=as_tensor(poses[:, 120:165]), transl=as_tensor(transl),
        )
    expected = output.joints[:, :22].double().numpy()
    rest = load_body_model(path).rest_joints(betas)
    ours = smplx_body_joints(poses, rest_joints=rest, translation=transl)
    np.testing.assert_allclose(ours, expected, atol=2e-5)
