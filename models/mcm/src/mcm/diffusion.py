"""Gaussian diffusion with x0 prediction: schedule, q_sample, masked MSE, DDPM and DDIM.

Conventions (guided-diffusion, as ported in MDM and fluide1022/MCM
``gaussian_diffusion.py``):

- linear betas ``linspace(beta_start * s, beta_end * s, N)`` with ``s = 1000 / N``
  (1e-4 .. 0.02 for N = 1000);
- ``q_sample(x0, t) = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps``;
- posterior ``q(x_{t-1} | x_t, x0)`` with mean
  ``beta_t sqrt(abar_{t-1}) / (1 - abar_t) x0 + (1 - abar_{t-1}) sqrt(alpha_t) / (1 - abar_t) x_t``
  and the "fixed small" variance ``beta_t (1 - abar_{t-1}) / (1 - abar_t)``;
- no clipping of x0 (motion features are not bounded to [-1, 1]).

``model_fn(x_t, t) -> x0_hat`` is any callable; guidance is composed outside
(see :func:`mcm.sample.guided_model_fn`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import torch


def linear_betas(num_steps: int, beta_start: float = 1e-4, beta_end: float = 0.02) -> np.ndarray:
    """Linear schedule, rescaled to ``num_steps`` as in guided-diffusion (float64)."""
    scale = 1000.0 / num_steps
    return np.linspace(beta_start * scale, beta_end * scale, num_steps, dtype=np.float64)


def _extract(array: np.ndarray, timesteps: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    values = torch.from_numpy(array).to(device=timesteps.device)[timesteps].to(like.dtype)
    return values.view(-1, *([1] * (like.dim() - 1)))


class GaussianDiffusion:
    """Discrete-time Gaussian diffusion predicting x0.

    Parameters
    ----------
    num_steps : int
        Training steps N (1000).
    beta_start, beta_end : float
        Linear schedule ends (for N = 1000).
    """

    def __init__(self, num_steps: int = 1000, *, beta_start: float = 1e-4, beta_end: float = 0.02):
        if num_steps < 2:
            raise ValueError(f"num_steps must be >= 2, got {num_steps}")
        self.num_steps = int(num_steps)
        self.betas = linear_betas(self.num_steps, beta_start, beta_end)
        if self.betas[-1] > 1.0:
            # The 1000 / N rescaling of guided-diffusion pushes beta_end above 1 for
            # small N (N < 20 with the defaults): negative alphas, NaN coefficients.
            raise ValueError(
                f"num_steps={num_steps} rescales beta_end to {self.betas[-1]:g} > 1; use more steps "
                f"(>= {int(np.ceil(1000.0 * beta_end))} with beta_end={beta_end:g}), got {num_steps}"
            )
        alphas = 1.0 - self.betas
        self.alphas_cumprod = np.cumprod(alphas)
        self.alphas_cumprod_prev = np.append(1.0, self.alphas_cumprod[:-1])
        self.sqrt_alphas_cumprod = np.sqrt(self.alphas_cumprod)
        self.sqrt_one_minus_alphas_cumprod = np.sqrt(1.0 - self.alphas_cumprod)
        self.posterior_variance = self.betas * (1.0 - self.alphas_cumprod_prev) / (1.0 - self.alphas_cumprod)
        # The variance at t = 0 is 0; guided-diffusion logs the t = 1 value there instead.
        self.posterior_log_variance_clipped = np.log(
            np.append(self.posterior_variance[1], self.posterior_variance[1:])
        )
        self.posterior_mean_coef1 = self.betas * np.sqrt(self.alphas_cumprod_prev) / (1.0 - self.alphas_cumprod)
        self.posterior_mean_coef2 = (1.0 - self.alphas_cumprod_prev) * np.sqrt(alphas) / (1.0 - self.alphas_cumprod)

    # -- forward process ---------------------------------------------------------
    def q_sample(self, x0: torch.Tensor, timesteps: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """``sqrt(abar_t) x0 + sqrt(1 - abar_t) noise``."""
        return (
            _extract(self.sqrt_alphas_cumprod, timesteps, x0) * x0
            + _extract(self.sqrt_one_minus_alphas_cumprod, timesteps, x0) * noise
        )

    def q_posterior(self, x0: torch.Tensor, x_t: torch.Tensor, timesteps: torch.Tensor):
        """Mean and variance of ``q(x_{t-1} | x_t, x0)``."""
        mean = _extract(self.posterior_mean_coef1, timesteps, x_t) * x0 + _extract(
            self.posterior_mean_coef2, timesteps, x_t
        ) * x_t
        return mean, _extract(self.posterior_variance, timesteps, x_t)

    # -- training -----------------------------------------------------------------
    def training_loss(
        self,
        model_fn: Callable,
        x0: torch.Tensor,
        timesteps: torch.Tensor,
        noise: torch.Tensor,
        *,
        valid: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Masked MSE between the predicted and the true x0, one value per item.

        The squared error is summed over valid frames and features and divided
        by ``valid frames x features`` (MDM ``masked_l2``), so padding does not
        dilute the loss.

        Parameters
        ----------
        model_fn : callable
            ``model_fn(x_t, t) -> x0_hat``.
        x0 : (B, T, F) tensor
        timesteps : (B,) int tensor
        noise : (B, T, F) tensor
        valid : (B, T) bool tensor, optional

        Returns
        -------
        (B,) tensor
        """
        x_t = self.q_sample(x0, timesteps, noise)
        prediction = model_fn(x_t, timesteps)
        return masked_mse(prediction, x0, valid)

    # -- sampling -------------------------------------------------------------------
    @torch.no_grad()
    def ddpm_sample(
        self,
        model_fn: Callable,
        shape: tuple,
        *,
        generator: torch.Generator | None = None,
        device="cpu",
        progress: Callable | None = None,
        constrain: Callable | None = None,
    ) -> torch.Tensor:
        """Ancestral sampling over all N steps (fixed-small variance).

        ``constrain(x) -> x``, when given, is applied to the initial noise and
        after every step (in-painting, e.g. :mod:`mcm.longform`'s overlaps).
        """
        constrain = constrain or (lambda value: value)
        x = constrain(torch.randn(shape, generator=generator, device=device))
        for step in reversed(range(self.num_steps)):
            t = torch.full((shape[0],), step, dtype=torch.long, device=device)
            x0_hat = model_fn(x, t)
            mean, _ = self.q_posterior(x0_hat, x, t)
            if step > 0:
                noise = torch.randn(shape, generator=generator, device=device)
                log_var = _extract(self.posterior_log_variance_clipped, t, x)
                x = mean + torch.exp(0.5 * log_var) * noise
            else:
                x = mean
            x = constrain(x)
            if progress is not None:
                progress(self.num_steps - step)
        return x

    def ddim_timesteps(self, num_inference_steps: int) -> np.ndarray:
        """Evenly spaced training steps, descending, from N-1 down to 0."""
        if not 1 <= num_inference_steps <= self.num_steps:
            raise ValueError(f"ddim steps must be in [1, {self.num_steps}], got {num_inference_steps}")
        return np.unique(np.linspace(0, self.num_steps - 1, num_inference_steps).round().astype(np.int64))[::-1]

    @torch.no_grad()
    def ddim_sample(
        self,
        model_fn: Callable,
        shape: tuple,
        *,
        num_inference_steps: int = 50,
        eta: float = 0.0,
        generator: torch.Generator | None = None,
        device="cpu",
        progress: Callable | None = None,
        constrain: Callable | None = None,
    ) -> torch.Tensor:
        """DDIM sampling (Song et al. 2021) on a sub-sequence of the training steps.

        ``eta = 0`` is deterministic given the initial noise; ``eta = 1``
        matches DDPM's variance on the sub-sequence.  ``constrain`` as in
        :meth:`ddpm_sample`.
        """
        constrain = constrain or (lambda value: value)
        steps = self.ddim_timesteps(num_inference_steps)
        x = constrain(torch.randn(shape, generator=generator, device=device))
        for index, step in enumerate(steps):
            t = torch.full((shape[0],), int(step), dtype=torch.long, device=device)
            x0_hat = model_fn(x, t)
            abar_t = float(self.alphas_cumprod[step])
            abar_prev = float(self.alphas_cumprod[steps[index + 1]]) if index + 1 < len(steps) else 1.0
            eps_hat = (x - abar_t**0.5 * x0_hat) / (1.0 - abar_t) ** 0.5
            sigma = eta * ((1 - abar_prev) / (1 - abar_t)) ** 0.5 * (1 - abar_t / abar_prev) ** 0.5
            x = abar_prev**0.5 * x0_hat + max(1 - abar_prev - sigma**2, 0.0) ** 0.5 * eps_hat
            if sigma > 0:
                x = x + sigma * torch.randn(shape, generator=generator, device=device)
            x = constrain(x)
            if progress is not None:
                progress(index + 1)
        return x


def masked_mse(prediction: torch.Tensor, target: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
    """Per-item mean squared error over valid frames and all features, shape (B,)."""
    squared = (prediction - target) ** 2
    if valid is None:
        return squared.flatten(1).mean(dim=1)
    weights = valid.to(squared.dtype)[:, :, None]
    count = weights.sum(dim=(1, 2)) * squared.shape[-1]
    return (squared * weights).sum(dim=(1, 2)) / count.clamp_min(1.0)
