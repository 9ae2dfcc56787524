"""The T2M evaluator bridge against the reference networks, on a random checkpoint.

The public checkpoint is not available to the tests: they rebuild the random
checkpoint of tests/data/t2m/README.md (same keys and shapes as finest.tar),
save it, load it with :func:`motionkit.t2m.load_evaluator` and compare the
embeddings with those the reference ``EvaluatorModelWrapper`` produced.
"""

from __future__ import annotations

import builtins
import sys

import numpy as np
import pytest

from motionkit import MissingDependencyError, ParameterError
from motionkit.t2m import POS_CATEGORIES, encode_captions, encode_tokens, load_evaluator
from t2m_random_checkpoint import load_layout, random_checkpoint

torch = pytest.importorskip("torch")

# float32 GRUs: the reference and motionkit run the same arithmetic in a
# different batch order; observed differences are ~2e-6 on values of ~1.
ATOL = 2e-5


@pytest.fixture(scope="module")
def ref(test_data_dir):
    with np.load(test_data_dir / "t2m" / "evaluator_reference.npz") as data:
        arrays = {key: data[key] for key in data.files}
    arrays["features"] = arrays["features"].astype(np.float32)
    arrays["word_embeddings"] = arrays["word_embeddings"].astype(np.float32)
    arrays["pos_one_hots"] = arrays["pos_one_hots"].astype(np.float32)
    return arrays


@pytest.fixture(scope="module")
def checkpoint_path(ref, tmp_path_factory):
    folder = tmp_path_factory.mktemp("t2m") / "text_mot_match" / "model"
    folder.mkdir(parents=True)
    path = folder / "finest.tar"
    torch.save(random_checkpoint(load_layout(), int(ref["seed"])), path)
    return path


@pytest.fixture(scope="module")
def checkpoint_state(checkpoint_path):
    # The saved file read back once (100 MB); tests that do not exercise file
    # reading pass this mapping to load_evaluator.
    return torch.load(checkpoint_path, weights_only=True)


@pytest.fixture(scope="module")
def evaluator(ref, checkpoint_path):
    return load_evaluator(checkpoint_path, mean=ref["mean"], std=ref["std"])


def test_module_keys_and_shapes_match_checkpoint_layout():
    from motionkit.t2m import networks

    layout = load_layout()  # read from the reference modules
    modules = {
        "movement_encoder": networks.MovementConvEncoder(259, 512, 512),
        "text_encoder": networks.TextEncoderBiGRUCo(300, 15, 512, 512),
        "motion_encoder": networks.MotionEncoderBiGRUCo(512, 1024, 512),
    }
    for name, module in modules.items():
        ours = {key: list(value.shape) for key, value in module.state_dict().items()}
        assert ours == {key: shape for key, shape in layout[name]}, name


def test_embeddings_match_reference(evaluator, ref):
    motion = evaluator.embed_motions(ref["features"], ref["lengths"])
    text = evaluator.embed_texts(ref["word_embeddings"], ref["pos_one_hots"], ref["cap_lens"])
    assert motion.shape == text.shape == (6, 512) and motion.dtype == np.float32
    np.testing.assert_allclose(motion, ref["motion_embeddings"], atol=ATOL, rtol=0)
    np.testing.assert_allclose(text, ref["text_embeddings"], atol=ATOL, rtol=0)
    # The reference returns rows sorted by motion length; motionkit keeps input order.
    assert not np.array_equal(ref["reference_row_order"], np.arange(6))


def test_small_batches_and_list_input_give_same_embeddings(evaluator, ref):
    whole = evaluator.embed_motions(ref["features"], ref["lengths"])
    chunked = evaluator.embed_motions(ref["features"], ref["lengths"], batch_size=2)
    clips = [clip[:length] for clip, length in zip(ref["features"], ref["lengths"])]
    listed = evaluator.embed_motions(clips)
    np.testing.assert_allclose(chunked, whole, atol=ATOL)
    np.testing.assert_allclose(listed, whole, atol=ATOL)


def test_foot_contacts_and_frames_beyond_length_are_ignored(evaluator, ref):
    base = evaluator.embed_motions(ref["features"], ref["lengths"])
    changed = ref["features"].copy()
    changed[..., -4:] = 1e3  # foot-contact channels
    for index, length in enumerate(ref["lengths"]):
        changed[index, length:] = -50.0  # frames after the end of each motion
    np.testing.assert_array_equal(evaluator.embed_motions(changed, ref["lengths"]), base)
    # ... while a change inside the valid part matters.
    inside = ref["features"].copy()
    inside[:, 0, 10] += 5.0
    assert np.abs(evaluator.embed_motions(inside, ref["lengths"]) - base).max() > 1e-3


def test_evaluator_normalisation_is_applied(checkpoint_state, ref, evaluator):
    # Raw features with the evaluator stats == pre-normalised features with identity stats.
    standard = load_evaluator(checkpoint_state, mean=np.zeros(263), std=np.ones(263))
    pre_normalised = (ref["features"] - ref["mean"]) / ref["std"]
    expected = evaluator.embed_motions(ref["features"], ref["lengths"])
    np.testing.assert_allclose(standard.embed_motions(pre_normalised, ref["lengths"]), expected, atol=ATOL)


def test_mean_std_from_npy_files_and_checkpoint_folder(checkpoint_path, ref, tmp_path, evaluator):
    np.save(tmp_path / "mean.npy", ref["mean"])
    np.save(tmp_path / "std.npy", ref["std"])
    root = checkpoint_path.parents[2]  # .../t2m (holds text_mot_match/model/finest.tar)
    from_files = load_evaluator(root, mean=tmp_path / "mean.npy", std=tmp_path / "std.npy")
    np.testing.assert_array_equal(
        from_files.embed_motions(ref["features"], ref["lengths"]),
        evaluator.embed_motions(ref["features"], ref["lengths"]),
    )


def test_loader_errors(tmp_path, checkpoint_state, ref):
    with pytest.raises(ParameterError, match="not found"):
        load_evaluator(tmp_path / "absent.tar", mean=ref["mean"], std=ref["std"])
    garbage = tmp_path / "garbage.tar"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(ParameterError, match="could not read"):
        load_evaluator(garbage, mean=ref["mean"], std=ref["std"])
    with pytest.raises(ParameterError, match="lacks"):
        load_evaluator({"text_encoder": {}}, mean=ref["mean"], std=ref["std"])
    extra = dict(checkpoint_state, motion_encoder=dict(checkpoint_state["motion_encoder"]))
    extra["motion_encoder"]["extra.weight"] = torch.zeros(1)
    with pytest.raises(ParameterError, match="does not match"):
        load_evaluator(extra, mean=ref["mean"], std=ref["std"])
    with pytest.raises(ParameterError, match=r"shape \(263,\)"):
        load_evaluator(checkpoint_state, mean=ref["mean"][:251], std=ref["std"][:251])
    with pytest.raises(ParameterError, match="> 0"):
        load_evaluator(checkpoint_state, mean=ref["mean"], std=np.zeros(263))


def test_embedding_input_errors(evaluator, ref):
    with pytest.raises(ParameterError, match=r"\(N, T, 263\)"):
        evaluator.embed_motions(ref["features"][..., :259], ref["lengths"])
    with pytest.raises(ParameterError, match="lengths are required"):
        evaluator.embed_motions(ref["features"])
    with pytest.raises(ParameterError, match=r"lengths must lie in \[4, min\(frames, 196\)\]"):
        evaluator.embed_motions(ref["features"], np.array([64, 40, 52, 17, 44, 65]))
    with pytest.raises(ParameterError, match="one per motion"):
        evaluator.embed_motions(ref["features"], ref["lengths"][:3])
    with pytest.raises(ParameterError, match="pos_one_hots"):
        evaluator.embed_texts(ref["word_embeddings"], ref["pos_one_hots"][..., :14], ref["cap_lens"])
    with pytest.raises(ParameterError, match="caption lengths"):
        evaluator.embed_texts(ref["word_embeddings"], ref["pos_one_hots"], ref["cap_lens"] + 1)


def test_missing_torch_raises_missing_dependency(monkeypatch):
    real_import = builtins.__import__

    def no_torch(name, *args, **kwargs):
        if name == "torch" or name.startswith("torch."):
            raise ImportError("No module named 'torch'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_torch)
    for module in [name for name in sys.modules if name == "motionkit.t2m.networks"]:
        monkeypatch.delitem(sys.modules, module)
    with pytest.raises(MissingDependencyError, match=r"pip install 'motionkit\[torch\]'"):
        load_evaluator("finest.tar", mean=np.zeros(263), std=np.ones(263))


# ------------------------------------------------------------------ token arrays
def test_encode_tokens_layout():
    vectors = {word: np.full(300, float(index)) for index, word in enumerate(["sos", "eos", "unk", "a", "walk", "left"])}
    words, pos, length = encode_tokens(["a/DET", "man/NOUN", "walk/VERB", "left/ADV"], vectors)
    assert words.shape == (22, 300) and pos.shape == (22, 15) and length == 6
    np.testing.assert_array_equal(words[:7, 0], [0, 3, 2, 4, 5, 1, 2])  # sos a unk(man) walk left eos unk
    assert np.all(words[6:, 0] == 2)
    expected = ["OTHER", "DET", "OTHER", "Act_VIP", "Loc_VIP", "OTHER", "OTHER"]
    assert [POS_CATEGORIES[i] for i in pos[:7].argmax(axis=1)] == expected
    np.testing.assert_array_equal(pos.sum(axis=1), 1.0)
    long_words, _, long_length = encode_tokens(["a/DET"] * 25, vectors)
    assert long_length == 22 and long_words[-1, 0] == 1  # cropped to 20, eos last
    stacked = encode_captions([["a/DET"], ["walk/VERB"] * 3], vectors)
    assert stacked[0].shape == (2, 22, 300) and stacked[2].tolist() == [3, 5]
    with pytest.raises(ParameterError, match="sos, eos and unk"):
        encode_tokens(["a/DET"], {"a": np.zeros(300)})
    with pytest.raises(ParameterError, match="word/POS"):
        encode_tokens(["a"], vectors)


def test_encode_tokens_matches_reference_word_vectorizer(test_data_dir):
    import json

    with open(test_data_dir / "t2m" / "tokens_reference.json") as handle:
        reference = json.load(handle)
    vocab = np.load(test_data_dir / "t2m" / "tokens_vocab_vectors.npy")
    vectors = dict(zip(reference["words"], vocab))
    for case in reference["cases"]:
        words, pos, length = encode_tokens(case["tokens"], vectors)
        assert length == case["cap_len"], case["tokens"]
        np.testing.assert_array_equal(words, vocab[case["vocab_rows"]])
        np.testing.assert_array_equal(pos.argmax(axis=1), case["pos_index"])
        np.testing.assert_array_equal(pos.sum(axis=1), 1.0)
