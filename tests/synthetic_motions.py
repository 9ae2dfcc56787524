"""The seeded 22-joint test motions now live in :mod:`motionkit.synthetic` (one home for synthetic data)."""

from motionkit.synthetic import MOTION_FPS as FPS  # noqa: F401
from motionkit.synthetic import all_motions, jumping, short_clip, standing, turning, walking  # noqa: F401
