"""motionkit.metrics."""

from .fid import fid, frechet_distance, normalize_by  # noqa: E402,F401
from .diversity import diversity  # noqa: E402,F401
from .bas import beat_align_score  # noqa: E402,F401
from .pfc import pfc  # noqa: E402,F401
from .t2m import r_precision, matching_score, multimodality, replicate, replication_statistics  # noqa: E402,F401
