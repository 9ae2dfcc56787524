"""Device pins of long-form sampling without a GPU (issue 25).

A tensor on PyTorch's ``meta`` device has a shape and a dtype but no data, and PyTorch refuses to
mix it with a CPU tensor in arithmetic.  So a helper that builds an intermediate tensor on the CPU
instead of on its input's device -- the bug a CUDA run would hit -- fails here on a machine with no
accelerator, while the correct code keeps every result on the input's device.
"""

from __future__ import annotations

import pytest
import torch

from mcm.longform import inpaint_overlaps, plan_windows


@pytest.mark.parametrize("blend", ["copy", "linear"])
def test_inpainting_stays_on_the_input_device(blend):
    plan = plan_windows(30, 12, 6)
    windows = torch.zeros(2 * plan.count, plan.window, 263, device="meta")
    out = inpaint_overlaps(windows, plan, 2, blend=blend)
    assert out.device.type == "meta" and out.shape == windows.shape and out.dtype == windows.dtype
