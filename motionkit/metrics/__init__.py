"""motionkit.metrics."""

from .fid import fid, frechet_distance, normalize_by  # noqa: E402,F401
from .diversity import diversity  # noqa: E402,F401
from .bas import beat_align_score  # noqa: E402,F401
from .pfc import pfc  # noqa: E402,F401
from .t2m import r_precision, matching_score, multimodality, replicate, replication_statistics  # noqa: E402,F401
from .beat_consistency import beat_consistency, speech_motion_beats  # noqa: E402,F401
from .l1div import l1_diversity  # noqa: E402,F401
from .srgr import srgr, srgr_rate  # noqa: E402,F401
from .face import face_lvd, face_mse  # noqa: E402,F401
from .fgd import fgd  # noqa: E402,F401
