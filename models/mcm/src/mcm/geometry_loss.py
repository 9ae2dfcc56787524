"""MDM's geometric losses on predicted 263-dim motion, through motionkit's torch path.

Tevet et al., "Human Motion Diffusion Model" (ICLR 2023), section 3: with the
joint positions ``FK(x)`` of a motion (here :func:`motionkit.features.hml263_to_joints`
of the de-normalised features, the same function as the numpy representation),

- position:  ``L_pos  = || FK(x0) - FK(x0_hat) ||^2``;
- velocity:  ``L_vel  = || (FK(x0)_{t+1} - FK(x0)_t) - (FK(x0_hat)_{t+1} - FK(x0_hat)_t) ||^2``;
- foot contact: ``L_foot = || (FK(x0_hat)_{t+1} - FK(x0_hat)_t) * f_t ||^2``, with ``f_t``
  the binary contacts of the ground truth's ankles and toes
  (:func:`motionkit.features.foot_contacts`, HumanML3D's 0.002 m^2 threshold).

Each term is a mean over the valid frames of the batch (MDM's ``masked_l2``:
squared errors summed over valid frames, divided by their number times the
values per frame).  The weights are MDM's ``lambda_rcxyz``, ``lambda_vel`` and
``lambda_fc``; all three are 0 by default (MCM trains with the x0 MSE alone).
"""

from __future__ import annotations

import torch

from motionkit.data import denormalize
from motionkit.features import foot_contacts, hml263_to_joints
from motionkit.skeleton import LEFT_FOOT_JOINTS, RIGHT_FOOT_JOINTS

TERMS = ("position", "velocity", "foot")
_FEET = list(LEFT_FOOT_JOINTS + RIGHT_FOOT_JOINTS)  # the order of foot_contacts' columns


def _masked_mean(squared: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
    """Mean of ``squared (B, T, ...)`` over the frames where ``frames (B, T)`` is True."""
    weight = frames.to(squared.dtype).reshape(frames.shape + (1,) * (squared.dim() - 2))
    per_frame = squared[0, 0].numel()
    return (squared * weight).sum() / (weight.sum() * per_frame).clamp_min(1.0)


class GeometryLoss:
    """Weighted position, velocity and foot-contact losses of normalised predictions.

    Parameters
    ----------
    mean, std : array_like, shape (263,)
        The statistics the motions were normalised with (``MotionWindows.mean`` / ``.std``).
    position_weight, velocity_weight, foot_weight : float
        ``lambda_pos``, ``lambda_vel``, ``lambda_foot``.
    """

    def __init__(self, mean, std, *, position_weight: float, velocity_weight: float, foot_weight: float):
        self.mean, self.std = mean, std
        self.weights = {"position": float(position_weight), "velocity": float(velocity_weight),
                        "foot": float(foot_weight)}

    @classmethod
    def from_config(cls, config, mean, std) -> "GeometryLoss | None":
        """The loss of a config's ``geometry_*_weight`` fields; None when they are all 0."""
        weights = (config.geometry_position_weight, config.geometry_velocity_weight, config.geometry_foot_weight)
        if not any(weights):
            return None
        return cls(mean, std, position_weight=weights[0], velocity_weight=weights[1], foot_weight=weights[2])

    def terms(self, prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor) -> dict:
        """The three unweighted terms of normalised ``prediction``, ``target`` ``(B, T, 263)``, ``valid (B, T)``."""
        predicted = hml263_to_joints(denormalize(prediction, self.mean, self.std), mask=valid)
        with torch.no_grad():
            true = hml263_to_joints(denormalize(target, self.mean, self.std), mask=valid)
            contacts = foot_contacts(true)  # (B, T - 1, 4)
        pairs = valid[:, 1:] & valid[:, :-1]
        predicted_step = predicted[:, 1:] - predicted[:, :-1]
        feet_step = predicted_step[:, :, _FEET] * contacts[..., None]
        return {
            "position": _masked_mean((predicted - true) ** 2, valid),
            "velocity": _masked_mean((predicted_step - (true[:, 1:] - true[:, :-1])) ** 2, pairs),
            "foot": _masked_mean(feet_step**2, pairs),
        }

    def __call__(self, prediction, target, valid) -> tuple[torch.Tensor, dict]:
        """Weighted sum of the terms, and the terms as floats (for logs)."""
        terms = self.terms(prediction, target, valid)
        total = sum(self.weights[name] * terms[name] for name in TERMS)
        return total, {name: float(terms[name].detach()) for name in TERMS}
