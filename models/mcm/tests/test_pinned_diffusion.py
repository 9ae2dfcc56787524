"""Samplers and schedule of the MCM diffusion against closed forms (issue 16).

The variance recursions below come from Gaussian conditioning of the forward
process (as in ``test_mcm_diffusion.py``), not from the posterior formulas of
the implementation.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mcm import GaussianDiffusion, masked_mse

N_STEPS = 20


def _alpha_bars(n: int) -> tuple[np.ndarray, np.ndarray]:
    scale = 1000.0 / n
    betas = np.linspace(1e-4 * scale, 0.02 * scale, n)
    return betas, np.cumprod(1.0 - betas)


class _Recorder:
    """A model predicting a constant x0 that records every x_t it is shown."""

    def __init__(self, x0: torch.Tensor):
        self.x0, self.seen = x0, []

    def __call__(self, x_t, t):
        self.seen.append((int(t[0]), x_t.clone()))
        return self.x0.expand_as(x_t)


def _conditioning(t: int, betas, abar) -> tuple[float, float]:
    """Coefficient of x_t and variance of x_{t-1} | x_t, x0 = 0, by Gaussian conditioning."""
    var1 = 1 - abar[t - 1]
    alpha = 1 - betas[t]
    var2 = alpha * var1 + betas[t]
    cov12 = np.sqrt(alpha) * var1
    return cov12 / var2, var1 - cov12**2 / var2


@pytest.mark.parametrize("sampler", ["ddpm", "ddim_eta1"])
def test_ancestral_noise_has_the_posterior_variance(sampler):
    betas, abar = _alpha_bars(N_STEPS)
    diffusion = GaussianDiffusion(N_STEPS)
    recorder = _Recorder(torch.zeros(1, 1, 1))
    shape = (40000, 1, 1)
    generator = torch.Generator().manual_seed(11)
    if sampler == "ddpm":
        out = diffusion.ddpm_sample(recorder, shape, generator=generator)
    else:
        out = diffusion.ddim_sample(recorder, shape, num_inference_steps=N_STEPS, eta=1.0, generator=generator)
    assert [t for t, _ in recorder.seen] == list(range(N_STEPS - 1, -1, -1))
    # x_{N-1} ~ N(0, 1); then Var(x_{t-1}) = b_t^2 Var(x_t) + v_t.
    expected_var = 1.0
    for t, x_t in recorder.seen:
        assert float(x_t.var()) == pytest.approx(expected_var, rel=0.03), t
        if t > 0:
            b, v = _conditioning(t, betas, abar)
            expected_var = b * b * expected_var + v
    # The last step returns the posterior mean with x0 = 0 and abar_{-1} = 1: exactly x0.
    torch.testing.assert_close(out, torch.zeros(shape), rtol=0, atol=1e-6)


def test_deterministic_ddim_keeps_the_predicted_noise():
    # With eta = 0 and a constant x0 prediction c, every x_t on the trajectory is
    # sqrt(abar_t) c + sqrt(1 - abar_t) eps with the same eps (the initial noise).
    _, abar = _alpha_bars(N_STEPS)
    diffusion = GaussianDiffusion(N_STEPS)
    c = torch.full((1, 1, 3), 0.5)
    recorder = _Recorder(c)
    generator = torch.Generator().manual_seed(12)
    initial = torch.randn((4, 2, 3), generator=torch.Generator().manual_seed(12))
    out = diffusion.ddim_sample(recorder, (4, 2, 3), num_inference_steps=5, generator=generator)
    steps = [t for t, _ in recorder.seen]
    assert steps == [19, 14, 10, 5, 0]
    torch.testing.assert_close(recorder.seen[0][1], initial)
    eps0 = None
    for t, x_t in recorder.seen[1:]:
        eps = (x_t.double() - np.sqrt(abar[t]) * c.double()) / np.sqrt(1 - abar[t])
        eps0 = eps if eps0 is None else eps0
        torch.testing.assert_close(eps, eps0, rtol=0, atol=1e-5)
    # The first x_T is N(0, 1), not sqrt(1 - abar_T) eps: after the first step the
    # noise is x_T / sqrt(1 - abar_T).
    torch.testing.assert_close(eps0.float(), initial / float(np.sqrt(1 - abar[19])), rtol=0, atol=1e-5)
    torch.testing.assert_close(out, c.expand(4, 2, 3), rtol=0, atol=1e-5)


def test_progress_counts_every_step():
    diffusion = GaussianDiffusion(N_STEPS)
    seen = []
    model = _Recorder(torch.zeros(1, 1, 1))
    diffusion.ddpm_sample(model, (2, 1, 1), generator=torch.Generator().manual_seed(0), progress=seen.append)
    assert seen == list(range(1, N_STEPS + 1))
    seen.clear()
    diffusion.ddim_sample(model, (2, 1, 1), num_inference_steps=4, progress=seen.append,
                          generator=torch.Generator().manual_seed(0))
    assert seen == [1, 2, 3, 4]


def test_ddim_timesteps_are_evenly_spaced_and_checked():
    diffusion = GaussianDiffusion(40)
    np.testing.assert_array_equal(diffusion.ddim_timesteps(4), [39, 26, 13, 0])
    np.testing.assert_array_equal(diffusion.ddim_timesteps(1), [0])
    np.testing.assert_array_equal(diffusion.ddim_timesteps(40), np.arange(39, -1, -1))
    for bad in (0, 41):
        with pytest.raises(ValueError, match=rf"\[1, 40\], got {bad}"):
            diffusion.ddim_timesteps(bad)


def test_too_few_steps_are_refused():
    # The linear schedule rescaled by 1000 / N reaches beta = 20 / N: above 1 (a
    # negative alpha, NaN square roots) for N < 20.
    for n in (1, 19):
        with pytest.raises(ValueError, match=rf"\bnum_steps\b.*got {n}"):
            GaussianDiffusion(n)
    assert GaussianDiffusion(20).betas[-1] == pytest.approx(1.0)


def test_clipped_log_variance_repeats_the_first_positive_value():
    # guided-diffusion: log posterior variance with the t = 0 entry (a zero) replaced by t = 1.
    betas, abar = _alpha_bars(N_STEPS)
    diffusion = GaussianDiffusion(N_STEPS)
    _, v1 = _conditioning(1, betas, abar)
    assert diffusion.posterior_log_variance_clipped[0] == pytest.approx(np.log(v1), rel=1e-12)
    for t in (1, 7, 19):
        assert diffusion.posterior_log_variance_clipped[t] == pytest.approx(np.log(_conditioning(t, betas, abar)[1]),
                                                                            rel=1e-12)


def test_training_loss_of_an_identity_model_is_the_noise_residual():
    # model(x_t) = x_t: loss = mean(((sqrt(abar) - 1) x0 + sqrt(1 - abar) noise)^2).
    _, abar = _alpha_bars(N_STEPS)
    diffusion = GaussianDiffusion(N_STEPS)
    generator = torch.Generator().manual_seed(7)
    x0 = torch.randn(2, 5, 3, generator=generator, dtype=torch.float64)
    noise = torch.randn(2, 5, 3, generator=generator, dtype=torch.float64)
    t = torch.tensor([3, 15])
    valid = torch.tensor([[True] * 5, [True, True, False, False, False]])
    loss = diffusion.training_loss(lambda x_t, _: x_t, x0, t, noise, valid=valid)
    for row, (step, length) in enumerate(zip((3, 15), (5, 2))):
        residual = (np.sqrt(abar[step]) - 1) * x0[row, :length] + np.sqrt(1 - abar[step]) * noise[row, :length]
        assert float(loss[row]) == pytest.approx(float((residual**2).mean()), rel=1e-10)


def test_masked_mse_without_mask_and_with_an_empty_item():
    prediction = torch.tensor([[[1.0, 2.0], [3.0, 5.0]]])
    target = torch.zeros(1, 2, 2)
    assert float(masked_mse(prediction, target)[0]) == pytest.approx((1 + 4 + 9 + 25) / 4)
    # No valid frame: the count is clamped to 1 and the loss is 0, not NaN.
    assert float(masked_mse(prediction, target, torch.zeros(1, 2, dtype=torch.bool))[0]) == 0.0
    assert float(masked_mse(prediction, target, torch.tensor([[False, True]]))[0]) == pytest.approx((9 + 25) / 2)


def test_default_schedule_and_custom_beta_end():
    diffusion = GaussianDiffusion()
    assert diffusion.num_steps == 1000
    assert diffusion.betas[0] == pytest.approx(1e-4, rel=1e-12) and diffusion.betas[-1] == pytest.approx(0.02, rel=1e-12)
    # beta_end is rescaled by 1000 / N like beta_start: 0.01 * 10 at N = 100.
    custom = GaussianDiffusion(100, beta_start=2e-4, beta_end=0.01)
    assert custom.betas[0] == pytest.approx(2e-3, rel=1e-12) and custom.betas[-1] == pytest.approx(0.1, rel=1e-12)


def test_schedule_error_states_the_rescaled_beta_and_the_minimum():
    # N = 19: beta_end 0.02 * 1000 / 19 = 1.05263 > 1; 20 steps are needed.
    with pytest.raises(ValueError, match=r"rescales beta_end to 1\.05263 > 1.*\(>= 20 with beta_end=0\.02\), got 19"):
        GaussianDiffusion(19)
    with pytest.raises(ValueError, match=r"rescales beta_end to 10 > 1"):
        GaussianDiffusion(2)


def test_training_loss_passes_the_timesteps_to_the_model():
    diffusion = GaussianDiffusion(N_STEPS)
    x0 = torch.zeros(2, 3, 1, dtype=torch.float64)
    noise = torch.zeros_like(x0)
    t = torch.tensor([4, 9])
    # The model predicts x0_hat = t everywhere: the loss is t^2.
    loss = diffusion.training_loss(lambda x_t, steps: steps[:, None, None].to(x_t.dtype).expand_as(x_t), x0, t, noise)
    torch.testing.assert_close(loss, torch.tensor([16.0, 81.0], dtype=torch.float64))


def test_masked_mse_of_a_single_valid_value():
    # One valid frame of one feature: count 1, the loss is that squared error.
    loss = masked_mse(torch.tensor([[[3.0], [7.0]]]), torch.zeros(1, 2, 1), torch.tensor([[True, False]]))
    assert float(loss[0]) == 9.0
