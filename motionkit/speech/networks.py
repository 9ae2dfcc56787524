"""The encoder half of EMAGE's ``VAESKConv`` (the FGD feature extractor), as torch modules.

Re-implemented from the architecture of PantoMatrix ``emage_evaltools/motion_encoder.py``
(``LocalEncoder`` with ``SkeletonResidual`` stages from ``skeleton.py`` /
``skeleton_DME.py``): four stages, each

    ``tanh(pool(GroupNorm(conv_k4_s2(x)) + conv_k1_s2(x)))``

where both convolutions are *skeleton convolutions* (ordinary 1-d convolutions
over time whose weights are masked so that an output edge only sees the input
edges of its neighbourhood, :mod:`motionkit.speech.topology`) and ``pool``
averages groups of edges.  Input ``(B, T, 330)`` (55 SMPL-X joints x 6D
rotation), output ``(B, T / 16, 240)``; the reference's ``map2latent`` with
``variational = False``.

Parameter and buffer names follow the reference state dict (``layers.{i}.0.
residual.0.weight`` ...) so a checkpoint loads with ``strict=True``; the masks
and pooling matrices are rebuilt from the tree and compared with the stored
ones by :func:`motionkit.speech.encoder.load_fgd_encoder`.

Importing this module imports torch; only :mod:`motionkit.speech.encoder` does.
"""

from __future__ import annotations

from ._torch import require_torch
from .topology import StagePlan, encoder_plan

torch = require_torch()
nn = torch.nn
functional = torch.nn.functional

#: Temporal kernel, stride and padding of the strided convolution of every stage.
KERNEL_SIZE, STRIDE, PADDING = 4, 2, 1
#: Groups of the GroupNorm after the strided convolution (the reference's ``GroupNorm(10, C)``).
NORM_GROUPS = 10


def convolution_mask(neighbours, in_per_edge: int, out_per_edge: int, kernel_size: int):
    """``(C_out, C_in, kernel)`` 0/1 mask: output edge ``e`` reads the channels of the edges near ``e``."""
    mask = torch.zeros(out_per_edge * len(neighbours), in_per_edge * len(neighbours), kernel_size)
    for edge, near in enumerate(neighbours):
        columns = [index * in_per_edge + channel for index in near for channel in range(in_per_edge)]
        mask[edge * out_per_edge:(edge + 1) * out_per_edge, columns] = 1.0
    return mask


def pooling_matrix(groups, num_edges: int, per_edge: int):
    """``(C_out, C_in)`` matrix averaging the channels of each group of edges."""
    matrix = torch.zeros(len(groups) * per_edge, num_edges * per_edge)
    for output, group in enumerate(groups):
        for edge in group:
            for channel in range(per_edge):
                matrix[output * per_edge + channel, edge * per_edge + channel] = 1.0 / len(group)
    return matrix


class SkeletonConv(nn.Module):
    """A temporal convolution whose weight is multiplied by a fixed neighbourhood mask."""

    def __init__(self, plan: StagePlan, kernel_size: int, stride: int, padding: int):
        super().__init__()
        mask = convolution_mask(plan.neighbours, plan.in_per_edge, plan.out_per_edge, kernel_size)
        self.weight = nn.Parameter(torch.zeros_like(mask))
        self.bias = nn.Parameter(torch.zeros(mask.shape[0]))
        self.register_buffer("mask", mask)
        self.stride, self.padding = stride, padding

    def forward(self, inputs):
        # Explicit zero padding, then an unpadded convolution: bit-identical to the reference
        # (conv1d's own ``padding=`` takes another kernel path and differs by ~3e-6 after 4 stages).
        padded = functional.pad(inputs, (self.padding, self.padding))
        return functional.conv1d(padded, self.weight * self.mask, self.bias, stride=self.stride)


class SkeletonPool(nn.Module):
    """Mean over groups of edges (a fixed matrix applied to the channel axis)."""

    def __init__(self, plan: StagePlan):
        super().__init__()
        self.register_buffer("weight", pooling_matrix(plan.groups, plan.num_edges, plan.out_per_edge))

    def forward(self, inputs):
        return torch.matmul(self.weight, inputs)


class SkeletonStage(nn.Module):
    """One encoder stage: ``tanh(pool(norm(conv(x)) + shortcut(x)))``, time halved."""

    def __init__(self, plan: StagePlan):
        super().__init__()
        out_channels = plan.out_per_edge * plan.num_edges
        self.residual = nn.Sequential(SkeletonConv(plan, KERNEL_SIZE, STRIDE, PADDING),
                                      nn.GroupNorm(NORM_GROUPS, out_channels))
        self.shortcut = SkeletonConv(plan, 1, STRIDE, 0)
        # Index 0 is the pooling when there is one, as in the reference's state dict.
        self.common = nn.Sequential(*([SkeletonPool(plan)] if plan.pools else []), nn.Tanh())

    def forward(self, inputs):
        return self.common(self.residual(inputs) + self.shortcut(inputs))


class SkeletonEncoder(nn.Module):
    """The FGD encoder: ``(B, T, 6 J)`` rotations -> ``(B, T / 16, latent)`` features.

    Parameters
    ----------
    parents : array_like of int, shape (J,)
        Kinematic tree (SMPL-X: :data:`motionkit.skeleton.SMPLX_PARENTS`).
    """

    def __init__(self, parents):
        super().__init__()
        self.plans = encoder_plan(parents)
        self.layers = nn.ModuleList(nn.Sequential(SkeletonStage(plan)) for plan in self.plans)

    @property
    def input_channels(self) -> int:
        return self.plans[0].in_per_edge * self.plans[0].num_edges

    @property
    def latent_channels(self) -> int:
        return self.plans[-1].out_per_edge * len(self.plans[-1].groups)

    @property
    def frames_per_feature(self) -> int:
        return STRIDE ** len(self.plans)

    def forward(self, motions):
        features = motions.permute(0, 2, 1)
        for layer in self.layers:
            features = layer(features)
        return features.permute(0, 2, 1)
