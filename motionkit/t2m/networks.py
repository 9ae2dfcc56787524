"""The three networks of the public T2M evaluator (Guo et al., CVPR 2022).

Parameter names and shapes match the state dicts stored in the evaluator
checkpoint ``checkpoints/t2m/text_mot_match/model/finest.tar`` (keys
``movement_encoder``, ``text_encoder``, ``motion_encoder``), so the checkpoint
loads with ``strict=True``.  The modules are written for inference: callers put
them in ``eval()`` mode (dropout off).

Unlike the reference modules, the GRU encoders accept lengths in any order
(``pack_padded_sequence(enforce_sorted=False)``) and return rows in input order.

Importing this module imports torch; it is only imported by the functions of
:mod:`motionkit.t2m` that need it.
"""

from __future__ import annotations

from ._torch import require_torch

torch = require_torch()
nn = torch.nn
from torch.nn.utils.rnn import pack_padded_sequence  # noqa: E402


class MovementConvEncoder(nn.Module):
    """Two strided 1-d convolutions (time ÷ 4) and a per-step linear layer.

    Input ``(B, T, input_size)`` -> output ``(B, T // 4, output_size)``.
    The public evaluator has ``input_size = 263 - 4`` (foot contacts dropped),
    ``hidden_size = output_size = 512``.
    """

    def __init__(self, input_size: int = 259, hidden_size: int = 512, output_size: int = 512):
        super().__init__()
        # Indices 0 and 3 carry the weights (``main.0.*``, ``main.3.*``), as in
        # the checkpoint; dropout is kept at 1 and 4 so the indices line up.
        self.main = nn.Sequential(
            nn.Conv1d(input_size, hidden_size, kernel_size=4, stride=2, padding=1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
            nn.Conv1d(hidden_size, output_size, kernel_size=4, stride=2, padding=1),
            nn.Dropout(0.2),
            nn.LeakyReLU(0.2),
        )
        self.out_net = nn.Linear(output_size, output_size)

    def forward(self, motions):
        channels_first = motions.permute(0, 2, 1)
        return self.out_net(self.main(channels_first).permute(0, 2, 1))


class _BiGRUCoEncoder(nn.Module):
    """Shared part of the text and motion encoders: a 1-layer BiGRU whose two
    final hidden states (learned initial state ``hidden``) are concatenated and
    projected by ``output_net``."""

    def __init__(self, input_size: int, hidden_size: int, output_size: int):
        super().__init__()
        self.input_emb = nn.Linear(input_size, hidden_size)
        self.gru = nn.GRU(hidden_size, hidden_size, batch_first=True, bidirectional=True)
        self.output_net = nn.Sequential(
            nn.Linear(hidden_size * 2, hidden_size),
            nn.LayerNorm(hidden_size),
            nn.LeakyReLU(0.2),
            nn.Linear(hidden_size, output_size),
        )
        self.hidden = nn.Parameter(torch.zeros(2, 1, hidden_size))

    def _encode(self, inputs, lengths):
        embedded = self.input_emb(inputs)
        initial = self.hidden.repeat(1, inputs.shape[0], 1)
        packed = pack_padded_sequence(
            embedded, lengths.to("cpu", torch.int64), batch_first=True, enforce_sorted=False
        )
        _, last = self.gru(packed, initial)  # (2, B, H), rows back in input order
        return self.output_net(torch.cat([last[0], last[1]], dim=-1))


class TextEncoderBiGRUCo(_BiGRUCoEncoder):
    """Text encoder: word vectors (300-d GloVe) plus a linear embedding of the
    15-d POS one-hot, then the BiGRU.

    ``forward(word_embs (B, L, 300), pos_onehot (B, L, 15), cap_lens (B,))``
    -> ``(B, output_size)``; ``cap_lens`` counts the sos/eos tokens.
    """

    def __init__(self, word_size: int = 300, pos_size: int = 15, hidden_size: int = 512, output_size: int = 512):
        super().__init__(word_size, hidden_size, output_size)
        self.pos_emb = nn.Linear(pos_size, word_size)

    def forward(self, word_embs, pos_onehot, cap_lens):
        return self._encode(word_embs + self.pos_emb(pos_onehot), cap_lens)


class MotionEncoderBiGRUCo(_BiGRUCoEncoder):
    """Motion encoder over the movement features of :class:`MovementConvEncoder`.

    ``forward(movements (B, T // 4, 512), m_lens (B,))`` -> ``(B, output_size)``
    where ``m_lens`` are lengths in movement steps (frames // 4).
    """

    def __init__(self, input_size: int = 512, hidden_size: int = 1024, output_size: int = 512):
        super().__init__(input_size, hidden_size, output_size)

    def forward(self, movements, m_lens):
        return self._encode(movements, m_lens)
