"""MCM pins of the third mutation round (issue 16): the single-branch audio path and integer caption masks.

The single-branch reference composition uses the model's own sub-layers (each
pinned against a loop re-implementation in ``test_pinned_model.py``) and plain
tensor algebra for the wiring, as ``test_forward_composes_text_time_audio_and_both_branches``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from mcm.model import timestep_embedding
from test_pinned_model import _lin, _model, _tokens


def test_single_branch_adds_the_gated_audio_encoding_before_the_main_branch():
    model = _model(single_branch=True)
    assert model.single_branch and not hasattr(model, "control_branch")
    generator = torch.Generator().manual_seed(5)
    x_t = torch.randn(2, 9, 263, generator=generator)
    audio = torch.randn(2, 9, 4, generator=generator)
    t = torch.tensor([5, 801])
    valid = torch.tensor([[True] * 9, [True] * 5 + [False] * 4])
    with torch.no_grad():
        text = model.encode_text(_tokens([3, 1]))
        te = model.time_embed
        emb = _lin(F.silu(_lin(timestep_embedding(t, 16), te[0])), te[2]) + text.pooled
        h0 = _lin(x_t, model.joint_embed) + model.sequence_embedding[:9][None]
        enc = model.control_encoder.sound_proj
        mask = valid[:, :, None].float()
        encoded = _lin(F.silu(_lin(audio * mask, enc[0])), enc[2])

        def main_branch(h):
            for layer in model.main_branch:
                h = layer(h, emb, valid, text.tokens, text.mask)
            return _lin(h, model.out)

        for keep in (None, torch.tensor([False, True])):
            gate = mask if keep is None else mask * keep.float()[:, None, None]
            out = model(x_t, t, text, valid=valid, audio=audio, audio_keep=keep)
            torch.testing.assert_close(out, main_branch(h0 + encoded * gate), rtol=1e-4, atol=1e-4)
        # a dropped row is the text-only prediction
        dropped = model(x_t, t, text, valid=valid, audio=audio, audio_keep=torch.tensor([False, False]))
        torch.testing.assert_close(dropped, model(x_t, t, text, valid=valid), rtol=0, atol=0)


def test_integer_caption_keep_masks_act_like_boolean_ones():
    model = _model()
    with torch.no_grad():
        as_bool = model.encode_text(_tokens([2, 3]), keep=torch.tensor([True, False]))
        as_int = model.encode_text(_tokens([2, 3]), keep=torch.tensor([1, 0]))
        kept = model.encode_text(_tokens([2, 3]))
        null = model.encode_text(_tokens([1, 1], seed=1), keep=torch.tensor([False, False]))
    torch.testing.assert_close(as_int.pooled, as_bool.pooled, rtol=0, atol=0)
    torch.testing.assert_close(as_int.pooled[0], kept.pooled[0], rtol=0, atol=0)  # kept row: its own caption
    torch.testing.assert_close(as_int.pooled[1], null.pooled[0])  # dropped row: the null caption
    assert as_int.mask.tolist() == [[True, True, False], [True, False, False]]
