"""Load the public T2M evaluator checkpoint and embed motions and texts.

The evaluator of Guo et al. (EricGuo5513/text-to-motion) maps a HumanML3D
motion and a tokenised caption to 512-d embeddings on which the text-to-motion
metrics (:mod:`motionkit.metrics.t2m`) are computed.  Files a user needs
(from the ``t2m.zip`` evaluator download):

- ``checkpoints/t2m/text_mot_match/model/finest.tar`` -- the weights;
- ``checkpoints/t2m/Comp_v6_KLD01/meta/mean.npy`` and ``std.npy`` -- the
  normalisation the evaluator was trained with.  These are **not** the
  dataset's ``Mean.npy``/``Std.npy``: their root and foot-contact std is about
  1/25 of the dataset's.  Feeding dataset-normalised motions gives numbers far
  from the published ground-truth row (matching score ≈ 2.98, top-1 ≈ 0.51).

Motion preprocessing, in the reference's order: z-normalise with the evaluator
mean/std, zero every frame at or beyond the length (in normalised space, as the
reference's zero padding), pad to 196 frames, drop the 4 foot-contact channels,
run the movement encoder, then the motion GRU over ``length // 4`` steps.  The
reference wrapper sorts each batch by length and returns embeddings in that
sorted order; :class:`T2MEvaluator` returns them **in input order**.

torch is imported only when a function of this module needs it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from ..exceptions import ParameterError
from ..util import valid_finite

__all__ = ["T2MEvaluator", "load_evaluator", "load_public_evaluator", "EVALUATORS", "UNIT_LENGTH",
           "MAX_MOTION_LENGTH", "CHECKPOINT_KEYS"]

#: Frames per movement step (two stride-2 convolutions).
UNIT_LENGTH = 4
#: Frames every motion is padded to; longer motions are not part of the protocol.
MAX_MOTION_LENGTH = 196
#: The three state dicts of ``finest.tar``.
CHECKPOINT_KEYS = ("movement_encoder", "text_encoder", "motion_encoder")
#: Foot-contact channels at the end of the feature vector, never seen by the evaluator.
FOOT_CONTACT_CHANNELS = 4
#: The two public evaluators of text-to-motion (``checkpoints/{t2m,kit}/`` of its evaluator
#: download; ``utils/get_opt.py`` and ``data/dataset.py``): the features they take (HumanML3D
#: 263 at 20 FPS, KIT-ML 251 at 12.5 FPS, both padded to 196 frames in units of 4), the folder
#: of their normalisation, and the shortest motion their test sets keep (``min_motion_len``).
EVALUATORS = {
    "t2m": {"feature_dim": 263, "meta": "Comp_v6_KLD01", "fps": 20.0, "min_motion_len": 40},
    "kit": {"feature_dim": 251, "meta": "Comp_v6_KLD005", "fps": 12.5, "min_motion_len": 24},
}


def _load_stats(value, name: str) -> np.ndarray:
    if isinstance(value, (str, os.PathLike)):
        from ..io import InputFileError, load_npy

        try:
            value = load_npy(value)  # a regular file, header checked before data
        except InputFileError:
            raise
        except (OSError, ValueError) as error:
            raise ParameterError(f"could not read {name} from {os.fspath(value)!r}: {error}") from None
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 1:
        raise ParameterError(f"{name} must be a vector (D,), got shape {array.shape}")
    valid_finite(array, name)
    return array


class T2MEvaluator:
    """The three evaluator networks plus the evaluator's own normalisation.

    Build it with :func:`load_evaluator`.  Embedding methods take numpy arrays,
    run without gradients in ``eval()`` mode and return float32 numpy arrays in
    input order.

    Parameters
    ----------
    movement_encoder, text_encoder, motion_encoder : torch.nn.Module
        Modules of :mod:`motionkit.t2m.networks` with loaded weights.
    mean, std : np.ndarray, shape (D,)
        Evaluator normalisation (``Comp_v6_KLD01/meta``), D = 263 for HumanML3D.
    device : str or torch.device
    """

    def __init__(self, movement_encoder, text_encoder, motion_encoder, *, mean, std, device="cpu"):
        from ._torch import require_torch

        self._torch = require_torch()
        self.device = self._torch.device(device)
        self.movement_encoder = movement_encoder.to(self.device).eval()
        self.text_encoder = text_encoder.to(self.device).eval()
        self.motion_encoder = motion_encoder.to(self.device).eval()
        self.mean = _load_stats(mean, "mean")
        self.std = _load_stats(std, "std")
        expected_dim = self.movement_encoder.main[0].in_channels + FOOT_CONTACT_CHANNELS
        for name, stats in (("mean", self.mean), ("std", self.std)):
            if stats.shape != (expected_dim,):
                raise ParameterError(
                    f"evaluator {name} must have shape ({expected_dim},) to match the checkpoint, "
                    f"got {stats.shape}"
                )
        if np.any(self.std <= 0):
            raise ParameterError(f"evaluator std must be > 0 everywhere, got min {self.std.min()!r}")

    @property
    def feature_dim(self) -> int:
        """Feature size the evaluator expects: 263 (HumanML3D) or 251 (KIT)."""
        return int(self.mean.shape[0])

    @property
    def word_dim(self) -> int:
        return int(self.text_encoder.pos_emb.out_features)

    @property
    def pos_dim(self) -> int:
        return int(self.text_encoder.pos_emb.in_features)

    # ------------------------------------------------------------------ motions
    def prepare_motions(self, features, lengths=None):
        """Evaluator input of raw features: normalised, zero-padded to 196 frames.

        Parameters
        ----------
        features : array_like, shape (N, T, D), or a sequence of (T_i, D) arrays
            Raw (de-normalised) HumanML3D features, D = :attr:`feature_dim`.
            Frames at or beyond each length are ignored.
        lengths : array_like of int, shape (N,), optional
            Valid frames per motion, 4 <= length <= min(T, 196); required for an
            array, taken from each array's length for a sequence.  Lengths that
            are not multiples of 4 are used as the reference would: the motion
            GRU runs over ``length // 4`` steps.

        Returns
        -------
        motions : np.ndarray, shape (N, 196, D - 4), float32
            Foot contacts dropped.
        lengths : np.ndarray, shape (N,), int64
        """
        dim = self.feature_dim
        if isinstance(features, np.ndarray) or not isinstance(features, Sequence):
            array = np.asarray(features)
            if array.ndim != 3 or array.shape[-1] != dim:
                raise ParameterError(f"features must have shape (N, T, {dim}), got {array.shape}")
            if lengths is None:
                raise ParameterError("lengths are required when features is one padded (N, T, D) array")
            clips = list(array)
        else:
            clips = [np.asarray(clip) for clip in features]
            for index, clip in enumerate(clips):
                if clip.ndim != 2 or clip.shape[-1] != dim:
                    raise ParameterError(f"features[{index}] must have shape (T, {dim}), got {clip.shape}")
            if lengths is None:
                lengths = [clip.shape[0] for clip in clips]
        if len(clips) == 0:
            raise ParameterError("features holds no motion")
        lengths = np.asarray(lengths)
        if lengths.shape != (len(clips),) or not np.issubdtype(lengths.dtype, np.integer):
            raise ParameterError(
                f"lengths must be {len(clips)} integers (one per motion), got {lengths.dtype} array of shape {lengths.shape}"
            )
        lengths = lengths.astype(np.int64)
        available = np.array([clip.shape[0] for clip in clips])
        bad = (lengths < UNIT_LENGTH) | (lengths > np.minimum(available, MAX_MOTION_LENGTH))
        if np.any(bad):
            index = int(np.flatnonzero(bad)[0])
            raise ParameterError(
                f"motion lengths must lie in [{UNIT_LENGTH}, min(frames, {MAX_MOTION_LENGTH})]; "
                f"motion {index} has length {int(lengths[index])} and {int(available[index])} frames"
            )
        kept = dim - FOOT_CONTACT_CHANNELS
        mean, std = self.mean[:kept], self.std[:kept]
        # Frames at or beyond the length stay 0 *in normalised space*, as the
        # reference pads after normalising; normalisation in float64 as its dataset.
        motions = np.zeros((len(clips), MAX_MOTION_LENGTH, kept), dtype=np.float32)
        for index, (clip, length) in enumerate(zip(clips, lengths)):
            valid = np.asarray(clip[:length, :kept], dtype=np.float64)
            valid_finite(valid, f"features[{index}][:{int(length)}]")
            motions[index, :length] = (valid - mean) / std
        return motions, lengths

    def embed_motions(self, features, lengths=None, *, batch_size: int = 256) -> np.ndarray:
        """Motion embeddings of raw HumanML3D features.

        Parameters
        ----------
        features, lengths
            As :meth:`prepare_motions`.
        batch_size : int, keyword-only
            Motions per forward pass (memory only; results do not depend on it
            beyond float rounding).

        Returns
        -------
        np.ndarray, shape (N, 512), float32, in input order.
        """
        motions, lengths = self.prepare_motions(features, lengths)
        torch = self._torch
        outputs = []
        with torch.no_grad():
            for start in range(0, len(motions), _positive(batch_size)):
                chunk = torch.from_numpy(motions[start : start + batch_size]).to(self.device)
                steps = torch.from_numpy(lengths[start : start + batch_size] // UNIT_LENGTH)
                movements = self.movement_encoder(chunk)
                outputs.append(self.motion_encoder(movements, steps).cpu().numpy())
        return np.concatenate(outputs, axis=0).astype(np.float32)

    # -------------------------------------------------------------------- texts
    def embed_texts(self, word_embeddings, pos_one_hots, lengths, *, batch_size: int = 256) -> np.ndarray:
        """Text embeddings of tokenised captions.

        The GloVe vocabulary is not shipped with motionkit: pass the per-token
        arrays the reference dataset builds (``sos`` + up to 20 ``word/POS``
        tokens + ``eos``, padded with ``unk`` to 22), e.g. with
        :func:`motionkit.t2m.text.encode_tokens` and your GloVe table.

        Parameters
        ----------
        word_embeddings : array_like, shape (N, L, 300)
            GloVe vector of each token.
        pos_one_hots : array_like, shape (N, L, 15)
            POS one-hot of each token (order :data:`motionkit.t2m.text.POS_CATEGORIES`).
        lengths : array_like of int, shape (N,)
            Tokens per caption *including* sos and eos (``cap_len``), 1..L;
            any order (the reference needs them sorted descending).
        batch_size : int, keyword-only

        Returns
        -------
        np.ndarray, shape (N, 512), float32, in input order.
        """
        words = np.asarray(word_embeddings)
        pos = np.asarray(pos_one_hots)
        if words.ndim != 3 or words.shape[-1] != self.word_dim:
            raise ParameterError(f"word_embeddings must have shape (N, L, {self.word_dim}), got {words.shape}")
        if pos.shape != words.shape[:2] + (self.pos_dim,):
            raise ParameterError(
                f"pos_one_hots must have shape {words.shape[:2] + (self.pos_dim,)} to match "
                f"word_embeddings, got {pos.shape}"
            )
        lengths = np.asarray(lengths)
        if lengths.shape != (words.shape[0],) or not np.issubdtype(lengths.dtype, np.integer):
            raise ParameterError(
                f"lengths must be {words.shape[0]} integers (tokens per caption), got shape {lengths.shape}"
            )
        if np.any(lengths < 1) or np.any(lengths > words.shape[1]):
            raise ParameterError(f"caption lengths must lie in [1, {words.shape[1]}], got {lengths.tolist()}")
        if words.shape[0] == 0:
            raise ParameterError("word_embeddings holds no caption")
        valid_finite(words, "word_embeddings")
        valid_finite(pos, "pos_one_hots")
        words = words.astype(np.float32)
        pos = pos.astype(np.float32)
        lengths = lengths.astype(np.int64)
        torch = self._torch
        outputs = []
        with torch.no_grad():
            for start in range(0, len(words), _positive(batch_size)):
                stop = start + batch_size
                outputs.append(
                    self.text_encoder(
                        torch.from_numpy(words[start:stop]).to(self.device),
                        torch.from_numpy(pos[start:stop]).to(self.device),
                        torch.from_numpy(lengths[start:stop]),
                    )
                    .cpu()
                    .numpy()
                )
        return np.concatenate(outputs, axis=0).astype(np.float32)


def _positive(value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ParameterError(f"batch_size must be a positive integer, got {value!r}")
    return int(value)


def _state_dicts(checkpoint, torch) -> Mapping:
    if isinstance(checkpoint, Mapping):
        return checkpoint
    path = os.fspath(checkpoint)
    if os.path.isdir(path):
        candidate = os.path.join(path, "text_mot_match", "model", "finest.tar")
        if not os.path.isfile(candidate):
            raise ParameterError(
                f"{path!r} is a folder without text_mot_match/model/finest.tar; pass the checkpoint file "
                "(checkpoints/t2m/text_mot_match/model/finest.tar)"
            )
        path = candidate
    if not os.path.lexists(path):
        raise ParameterError(f"evaluator checkpoint not found: {path!r}")
    from ..io import InputFileError, open_regular_file

    try:
        # weights_only: the file holds tensors, numbers and optimiser states; nothing in it
        # needs arbitrary unpickling.  A regular file within the byte limit (a FIFO cannot hang it).
        with open_regular_file(path) as handle:
            return torch.load(handle, map_location="cpu", weights_only=True)
    except InputFileError:
        raise
    except Exception as error:  # torch raises several types for unreadable files
        raise ParameterError(f"could not read the evaluator checkpoint {path!r}: {error}") from None


def load_evaluator(checkpoint, *, mean, std, device="cpu") -> T2MEvaluator:
    """Build a :class:`T2MEvaluator` from the public checkpoint.

    Parameters
    ----------
    checkpoint : str, os.PathLike or Mapping
        ``text_mot_match/model/finest.tar`` (or the ``checkpoints/t2m`` folder
        holding it), or the already loaded dict.  It must hold the state dicts
        ``movement_encoder``, ``text_encoder`` and ``motion_encoder``; layer
        sizes are read from their shapes, so the KIT checkpoint (251-d
        features) loads too.
    mean, std : array_like of shape (D,), or paths to ``.npy`` files, keyword-only
        The evaluator's normalisation, ``Comp_v6_KLD01/meta/mean.npy`` and
        ``std.npy`` (KIT: ``Comp_v6_KLD005/meta``).  Deliberately required: the
        dataset's ``Mean.npy``/``Std.npy`` are wrong here.
    device : str or torch.device, keyword-only

    Returns
    -------
    T2MEvaluator

    Raises
    ------
    motionkit.MissingDependencyError
        When torch is not installed.
    motionkit.ParameterError
        When the file is missing or unreadable, a state dict is absent, or its
        keys or shapes do not match the evaluator networks.
    """
    from ._torch import require_torch

    torch = require_torch()
    from . import networks

    state = _state_dicts(checkpoint, torch)
    missing = [key for key in CHECKPOINT_KEYS if key not in state]
    if missing:
        raise ParameterError(
            f"evaluator checkpoint lacks {missing}; expected the keys {list(CHECKPOINT_KEYS)} of "
            f"text_mot_match/model/finest.tar, got {sorted(map(str, state))}"
        )
    try:
        movement_state = state["movement_encoder"]
        text_state = state["text_encoder"]
        motion_state = state["motion_encoder"]
        conv_weight = movement_state["main.0.weight"]  # (hidden, D - 4, 4)
        movement_encoder = networks.MovementConvEncoder(
            input_size=conv_weight.shape[1],
            hidden_size=conv_weight.shape[0],
            output_size=movement_state["out_net.weight"].shape[0],
        )
        text_encoder = networks.TextEncoderBiGRUCo(
            word_size=text_state["pos_emb.weight"].shape[0],
            pos_size=text_state["pos_emb.weight"].shape[1],
            hidden_size=text_state["input_emb.weight"].shape[0],
            output_size=text_state["output_net.3.weight"].shape[0],
        )
        motion_encoder = networks.MotionEncoderBiGRUCo(
            input_size=motion_state["input_emb.weight"].shape[1],
            hidden_size=motion_state["input_emb.weight"].shape[0],
            output_size=motion_state["output_net.3.weight"].shape[0],
        )
        movement_encoder.load_state_dict(movement_state, strict=True)
        text_encoder.load_state_dict(text_state, strict=True)
        motion_encoder.load_state_dict(motion_state, strict=True)
    except (KeyError, RuntimeError, TypeError, AttributeError) as error:
        raise ParameterError(f"evaluator checkpoint does not match the T2M evaluator networks: {error}") from None
    return T2MEvaluator(movement_encoder, text_encoder, motion_encoder, mean=mean, std=std, device=device)


def load_public_evaluator(checkpoints, dataset: str = "t2m", *, device="cpu") -> T2MEvaluator:
    """The public HumanML3D (``"t2m"``) or KIT-ML (``"kit"``) evaluator from its ``checkpoints/`` folder.

    Reads ``checkpoints/{dataset}/text_mot_match/model/finest.tar`` and the
    normalisation ``checkpoints/{dataset}/{meta}/meta/mean.npy`` / ``std.npy``
    (:data:`EVALUATORS`: ``Comp_v6_KLD01`` for t2m, ``Comp_v6_KLD005`` for kit),
    and checks that the checkpoint takes that dataset's features (263 or 251).
    KIT-ML features are :func:`motionkit.features.joints_to_features` with
    ``with_target(KIT21, ...)`` (mm, 12.5 FPS), lengths in 12.5 FPS frames.
    """
    from pathlib import Path

    if dataset not in EVALUATORS:
        raise ParameterError(f"dataset must be one of {tuple(EVALUATORS)}, got {dataset!r}")
    options = EVALUATORS[dataset]
    folder = Path(checkpoints) / dataset
    meta = folder / options["meta"] / "meta"
    for needed in (folder / "text_mot_match" / "model" / "finest.tar", meta / "mean.npy", meta / "std.npy"):
        if not needed.is_file():
            raise ParameterError(f"{needed} not found: expected text-to-motion's checkpoints/{dataset}/ layout "
                                 f"(text_mot_match/model/finest.tar, {options['meta']}/meta/mean.npy, std.npy)")
    evaluator = load_evaluator(folder, mean=meta / "mean.npy", std=meta / "std.npy", device=device)
    if evaluator.feature_dim != options["feature_dim"]:
        raise ParameterError(f"the {dataset} evaluator takes {options['feature_dim']}-dim features, but "
                             f"{folder} holds one for {evaluator.feature_dim}")
    return evaluator
