"""Set-up shared by the dataset modules' ``scan``: input checksums, body model, audio and split notes."""

from __future__ import annotations

from pathlib import Path

from ..body import load_body_model
from ..exceptions import MotionkitError
from ..util import sha256_file

__all__ = ["input_name", "record_input", "body_model_file", "audio_options", "missing_splits_warning"]


def input_name(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when inside it, else its file name (manifest / index names)."""
    path = Path(path)
    return path.relative_to(root).as_posix() if path.is_relative_to(root) else path.name


def record_input(inputs: dict, path: Path, root: Path) -> None:
    """Add the sha256 of ``path`` (when it is a file) to ``inputs`` under its input name."""
    if Path(path).is_file():
        inputs[input_name(path, root)] = sha256_file(path)


def body_model_file(body_model, *, betas: str, inputs: dict):
    """Load ``--body-model`` and describe it for the manifest: ``(model, body_option)``."""
    model = load_body_model(body_model)
    name = Path(body_model).name
    inputs[f"body_model/{name}"] = model.sha256
    return model, {"model": "file", "path": name, "sha256": model.sha256, "betas": betas}


def require_model_type(model, expected: str, body_model, message: str) -> None:
    if model.model_type != expected:
        raise MotionkitError(f"{message}; {body_model} is a {model.model_type} model")


def audio_options(audio: bool, description: str) -> dict:
    """Manifest entries of the audio option (recipe recorded only when audio features are written)."""
    if not audio:
        return {"audio": None}
    from ..audio.features import AUDIO_RECIPE

    return {"audio": description, "audio_recipe": AUDIO_RECIPE}


def missing_splits_warning(where: str) -> str:
    return f"{where}: train/val/test.txt will be empty and Mean/Std come from all sequences"
