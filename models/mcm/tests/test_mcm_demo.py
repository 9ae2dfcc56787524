"""The tiny config on the converter's own output (``motionkit demo``)."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import mcm


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    from motionkit_cli.main import cli

    workdir = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(cli, ["demo", "--workdir", str(workdir), "-n", "4", "-j", "1"])
    if result.exit_code != 0 and "not implemented" in result.output:
        pytest.skip("motionkit demo is not available yet")
    assert result.exit_code == 0, result.output
    return workdir / "out"


def test_tiny_config_trains_and_samples_on_demo_output(demo_dir, tmp_path):
    config = mcm.load_config("tiny").replace(text_encoder="hashing")
    assert config.max_frames == 64 and config.latent_dim == 64
    trainer = mcm.make_trainer(demo_dir, stage="text", config=config, seed=0)
    assert trainer.windows.split == "train" and len(trainer.windows) >= 1
    losses = [trainer.step() for _ in range(5)]
    assert np.all(np.isfinite(losses))
    text_ckpt = trainer.save(tmp_path / "text.pt", data_dir=demo_dir)

    control = mcm.make_trainer(demo_dir, stage="control", init_checkpoint=text_ckpt, seed=0)
    assert control.windows.audio_dim == 35
    assert np.all(np.isfinite([control.step() for _ in range(3)]))
    control_ckpt = control.save(tmp_path / "control.pt", data_dir=demo_dir)

    loaded = mcm.load_checkpoint(control_ckpt)
    audio_file = sorted((demo_dir / "audio_features").glob("*.npy"))[0]
    features = mcm.generate(loaded, ["a dancer performs a basic dance"], frames=32,
                            audio_rows=mcm.load_audio_rows(audio_file), steps=5, seed=0)
    assert features.shape == (1, 32, 263) and np.all(np.isfinite(features))
    # The checkpoint carries the folder's statistics, so sampling needs no data folder.
    np.testing.assert_allclose(loaded.meta["mean"].numpy(), np.load(demo_dir / "Mean.npy"), rtol=1e-6)


def test_wav_audio_goes_through_the_converters_recipe(demo_dir):
    # `mcm sample --audio FILE.wav` must give the rows the converter stored for that music.
    import pandas as pd

    index = pd.read_csv(demo_dir / "index.csv")
    row = index[index["status"] == "ok"].iloc[0]
    stored = np.load(demo_dir / "audio_features" / f"{row['id']}.npy")
    wav = demo_dir.parent / "aist" / "music" / f"{row['music_id']}.wav"
    rows = mcm.load_audio_rows(wav)
    assert rows.shape[1] == stored.shape[1] == 35
    np.testing.assert_allclose(rows[: len(stored)], stored, rtol=1e-4, atol=1e-4)
