"""Gaussian diffusion: schedule, forward process and posterior against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mcm import GaussianDiffusion, linear_betas, masked_mse


def test_linear_betas_closed_form():
    betas = linear_betas(1000)
    assert betas.shape == (1000,) and betas.dtype == np.float64
    assert betas[0] == pytest.approx(1e-4, abs=1e-15) and betas[-1] == pytest.approx(0.02, abs=1e-15)
    np.testing.assert_allclose(np.diff(betas), (0.02 - 1e-4) / 999, rtol=1e-9)
    # guided-diffusion rescales the ends by 1000 / N for other step counts.
    np.testing.assert_allclose(linear_betas(100), np.linspace(1e-3, 0.2, 100), rtol=1e-12)


def test_cumulative_products_and_q_sample():
    diffusion = GaussianDiffusion(1000)
    betas = 1e-4 + (0.02 - 1e-4) * np.arange(1000) / 999
    alpha_bar = np.exp(np.cumsum(np.log1p(-betas)))
    np.testing.assert_allclose(diffusion.alphas_cumprod, alpha_bar, rtol=1e-10)
    assert alpha_bar[-1] < 5e-5  # x_T is essentially pure noise

    generator = torch.Generator().manual_seed(0)
    x0 = torch.randn(4, 10, 263, generator=generator, dtype=torch.float64)
    noise = torch.randn(4, 10, 263, generator=generator, dtype=torch.float64)
    timesteps = torch.tensor([0, 17, 500, 999])
    expected = torch.stack(
        [np.sqrt(alpha_bar[t]) * x0[i] + np.sqrt(1 - alpha_bar[t]) * noise[i] for i, t in enumerate(timesteps.tolist())]
    )
    torch.testing.assert_close(diffusion.q_sample(x0, timesteps, noise), expected, rtol=1e-12, atol=1e-12)


def test_q_sample_moments():
    diffusion = GaussianDiffusion(1000)
    t = 300
    x0 = torch.full((20000, 1, 4), 2.0, dtype=torch.float64)
    noise = torch.randn(x0.shape, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    samples = diffusion.q_sample(x0, torch.full((20000,), t), noise)
    abar = diffusion.alphas_cumprod[t]
    assert float(samples.mean()) == pytest.approx(2.0 * np.sqrt(abar), abs=0.01)
    assert float(samples.var()) == pytest.approx(1 - abar, rel=0.02)


@pytest.mark.parametrize("t", [1, 10, 400, 999])
def test_posterior_matches_gaussian_conditioning(t):
    """q(x_{t-1} | x_t, x0) from the joint Gaussian of (x_{t-1}, x_t) given x0."""
    diffusion = GaussianDiffusion(1000)
    abar_prev = diffusion.alphas_cumprod[t - 1]
    alpha = 1 - diffusion.betas[t]
    x0, x_t = 0.7, -1.3
    # x_{t-1} = sqrt(abar_prev) x0 + sqrt(1 - abar_prev) e1;  x_t = sqrt(alpha) x_{t-1} + sqrt(beta) e2
    mean1, var1 = np.sqrt(abar_prev) * x0, 1 - abar_prev
    mean2, var2 = np.sqrt(alpha) * mean1, alpha * var1 + (1 - alpha)
    cov12 = np.sqrt(alpha) * var1
    cond_mean = mean1 + cov12 / var2 * (x_t - mean2)
    cond_var = var1 - cov12**2 / var2
    mean, var = diffusion.q_posterior(
        torch.tensor([[x0]], dtype=torch.float64), torch.tensor([[x_t]], dtype=torch.float64), torch.tensor([t])
    )
    assert float(mean) == pytest.approx(cond_mean, rel=1e-9)
    assert float(var) == pytest.approx(cond_var, rel=1e-9)


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
def test_samplers_return_the_predicted_x0_of_an_oracle(sampler):
    # A model that always predicts the same x0 makes both samplers end exactly there.
    diffusion = GaussianDiffusion(100)
    target = torch.randn(2, 8, 5, generator=torch.Generator().manual_seed(3))
    calls = []

    def oracle(x_t, t):
        calls.append(int(t[0]))
        return target

    generator = torch.Generator().manual_seed(4)
    if sampler == "ddpm":
        out = diffusion.ddpm_sample(oracle, target.shape, generator=generator)
        assert calls == list(range(99, -1, -1))
    else:
        out = diffusion.ddim_sample(oracle, target.shape, num_inference_steps=10, generator=generator)
        assert calls[0] == 99 and calls[-1] == 0 and len(calls) == 10
    torch.testing.assert_close(out, target, rtol=0, atol=1e-5)


def test_masked_mse_ignores_padding():
    prediction = torch.randn(3, 6, 4, generator=torch.Generator().manual_seed(5))
    target = torch.randn(3, 6, 4, generator=torch.Generator().manual_seed(6))
    valid = torch.tensor([[True] * 6, [True] * 2 + [False] * 4, [True] * 5 + [False]])
    loss = masked_mse(prediction, target, valid)
    for row, length in enumerate([6, 2, 5]):
        expected = ((prediction[row, :length] - target[row, :length]) ** 2).mean()
        torch.testing.assert_close(loss[row], expected)
    changed = prediction.clone()
    changed[1, 2:] += 100.0
    torch.testing.assert_close(masked_mse(changed, target, valid), loss)
