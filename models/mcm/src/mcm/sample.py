"""Sampling with optional classifier-free guidance on text and on audio.

Guided x0 prediction (x0 space, as MDM does)::

    x0 = x0(null) + s_text (x0(text) - x0(null)) + s_audio (x0(text, audio) - x0(text))

``x0(text)`` is the main branch alone (the audio-free model the control stage
started from), ``x0(null)`` uses the learned null caption.  ``s = 1`` switches a
term off (one network evaluation fewer).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .checkpoint import LoadedModel
from .longform import BLENDS, inpaint_overlaps, plan_windows, stitch, window_rows
from .model import MCM, TextMemory


def guided_model_fn(
    model: MCM,
    text: TextMemory,
    *,
    valid: torch.Tensor,
    null_text: TextMemory | None = None,
    audio: torch.Tensor | None = None,
    guidance_text: float = 1.0,
    guidance_audio: float = 1.0,
):
    """``model_fn(x_t, t) -> x0`` with the guidance formula of the module docstring."""
    if guidance_text != 1.0 and null_text is None:
        raise ValueError("text guidance needs the null-caption memory")

    def model_fn(x_t, t):
        full = model(x_t, t, text, valid=valid, audio=audio)
        guided = full
        text_only = None
        if audio is not None and guidance_audio != 1.0:
            text_only = model(x_t, t, text, valid=valid)
            guided = text_only + guidance_audio * (full - text_only)
        if guidance_text != 1.0:
            if text_only is None:
                text_only = full if audio is None else model(x_t, t, text, valid=valid)
            unconditional = model(x_t, t, null_text, valid=valid)
            guided = guided + (guidance_text - 1.0) * (text_only - unconditional)
        return guided

    return model_fn


def _normalized_audio(loaded: LoadedModel, audio_rows: np.ndarray, frames: int) -> torch.Tensor:
    meta = loaded.meta
    if loaded.model.audio_dim is None:
        raise ValueError("this checkpoint has no control branch (text stage): it cannot take audio")
    rows = np.asarray(audio_rows, dtype=np.float32)
    if rows.ndim != 2 or rows.shape[1] != loaded.model.audio_dim:
        raise ValueError(f"audio rows must have shape (T, {loaded.model.audio_dim}), got {rows.shape}")
    if rows.shape[0] < frames:
        raise ValueError(f"{frames} frames asked but the audio has only {rows.shape[0]} rows (20 per second)")
    rows = rows[:frames]
    if meta.get("audio_mean") is not None:
        rows = (rows - meta["audio_mean"].numpy()) / meta["audio_std"].numpy()
    return torch.from_numpy(rows.astype(np.float32))


def _check_request(frames, steps, captions) -> None:
    """What one ``generate`` call may ask for: frames within the frame limit, a step count, a caption."""
    from motionkit.io import max_input_frames

    limit = max_input_frames()
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or not 1 <= frames <= limit:
        raise ValueError(f"frames must be an integer in [1, {limit}] (MOTIONKIT_MAX_FRAMES), got {frames!r}")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if len(captions) == 0:
        raise ValueError("no caption to sample")


@torch.no_grad()
def generate(
    loaded: LoadedModel,
    captions: list[str],
    *,
    frames: int,
    audio_rows: np.ndarray | None = None,
    sampler: str | None = None,
    steps: int | None = None,
    eta: float = 0.0,
    guidance_text: float | None = None,
    guidance_audio: float | None = None,
    seed: int = 0,
    device: str = "cpu",
    normalized: bool = False,
    window: int | None = None,
    overlap: int | None = None,
    blend: str = "copy",
) -> np.ndarray:
    """Sample one motion per caption, of any length.

    Parameters
    ----------
    loaded : LoadedModel
        From :func:`mcm.load_checkpoint`.
    captions : list of str
    frames : int
        Frames per motion (20 FPS).  Longer than ``window``: overlapping
        windows in-painted at every step (:mod:`mcm.longform`).
    audio_rows : (T, A) array, optional
        Raw audio-feature rows (the converter's recipe, one per frame, ``T >=
        frames``), shared by every caption; needs a control checkpoint.
    sampler : {"ddpm", "ddim"}, optional
        Default: the config's.
    steps : int, optional
        DDIM steps (default: the config's); DDPM always runs every step.
    eta : float
        DDIM noise (0: deterministic given the seed).
    guidance_text, guidance_audio : float, optional
        Classifier-free guidance scales (default: the config's; 1 = off).
    seed : int
        Seeds the initial and per-step noise.
    normalized : bool
        Return the model's normalised space instead of raw features.
    window : int, optional
        Frames per window (default and maximum: ``config.max_frames``).
    overlap : int, optional
        Frames shared by consecutive windows (default: ``window // 2``, EDGE's).
    blend : {"copy", "linear"}
        How the previous window's tail is in-painted into the next window's
        head at every step (:func:`mcm.longform.inpaint_overlaps`; "copy" is EDGE's).

    Returns
    -------
    np.ndarray, shape (len(captions), frames, 263), float32
        De-normalised with the checkpoint's (the folder's) Mean/Std, ready
        for ``motionkit eval`` and :func:`motionkit.features.hml263_to_joints`.
        Cost: ``steps x windows`` network evaluations per motion (batched).
    """
    model, diffusion, config = loaded.model.to(device).eval(), loaded.diffusion, loaded.config
    window = config.max_frames if window is None else int(window)
    if not 1 <= window <= config.max_frames:
        raise ValueError(f"window must be in [1, {config.max_frames}], got {window}")
    overlap = window // 2 if overlap is None else int(overlap)
    if blend not in BLENDS:
        raise ValueError(f"blend must be one of {BLENDS}, got {blend!r}")
    _check_request(frames, steps, captions)
    plan = plan_windows(frames, window, overlap)
    captions = [str(c) for c in captions]
    batch = len(captions)
    sampler = sampler or config.sampler
    steps = config.ddim_steps if steps is None else int(steps)
    guidance_text = config.guidance_text if guidance_text is None else float(guidance_text)
    guidance_audio = config.guidance_audio if guidance_audio is None else float(guidance_audio)

    # Window-major rows: item b, window i is row b * W + i.
    window_captions = [caption for caption in captions for _ in range(plan.count)]
    rows = len(window_captions)
    text = model.encode_text(loaded.text_encoder(window_captions).to(device))
    null_text = None
    if guidance_text != 1.0:
        null_text = model.encode_text(
            loaded.text_encoder(window_captions).to(device), keep=torch.zeros(rows, dtype=torch.bool, device=device)
        )
    audio = None
    if audio_rows is not None:
        audio = _normalized_audio(loaded, audio_rows, plan.frames)
        audio = torch.from_numpy(window_rows(audio.numpy(), plan)).to(device).repeat(batch, 1, 1)
    valid = torch.ones(rows, plan.window, dtype=torch.bool, device=device)
    model_fn = guided_model_fn(
        model, text, valid=valid, null_text=null_text, audio=audio,
        guidance_text=guidance_text, guidance_audio=guidance_audio,
    )
    generator = torch.Generator(device=device).manual_seed(int(seed))
    shape = (rows, plan.window, config.nfeats)
    constrain = None if plan.count == 1 else (lambda x: inpaint_overlaps(x, plan, batch, blend))
    if sampler == "ddpm":
        motion = diffusion.ddpm_sample(model_fn, shape, generator=generator, device=device, constrain=constrain)
    elif sampler == "ddim":
        motion = diffusion.ddim_sample(
            model_fn, shape, num_inference_steps=steps, eta=eta, generator=generator, device=device,
            constrain=constrain,
        )
    else:
        raise ValueError(f"sampler must be 'ddpm' or 'ddim', got {sampler!r}")
    motion = stitch(motion, plan, batch).float().cpu().numpy()
    if normalized:
        return motion
    mean = loaded.meta["mean"].numpy()
    std = loaded.meta["std"].numpy()
    return (motion * std + mean).astype(np.float32)


def load_audio_rows(path, *, fps: float = 20.0) -> np.ndarray:
    """Audio rows for sampling: a ``(T, A)`` ``.npy`` as is, or a ``.wav`` through motionkit's recipe."""
    from motionkit.io import load_npy

    path = Path(path)
    if path.suffix.lower() == ".npy":  # header checked, regular file, bounded (motionkit.io)
        rows = load_npy(path)
        if rows.ndim != 2 or rows.shape[0] < 1 or not np.all(np.isfinite(rows)):
            raise ValueError(f"{path}: audio rows must be a finite (T, A) array, got shape {rows.shape}")
        return rows.astype(np.float32)
    from motionkit.convert.audio import audio_features

    return audio_features(path, fps=fps).astype(np.float32)
