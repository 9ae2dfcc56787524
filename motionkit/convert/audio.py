"""Moved to :mod:`motionkit.audio.features`; kept so that existing imports keep working."""

from ..audio.features import AUDIO_COLUMNS, AUDIO_FEATURE_DIM, AUDIO_RECIPE, audio_features, rows_for_motion

__all__ = ["audio_features", "rows_for_motion", "AUDIO_FEATURE_DIM", "AUDIO_RECIPE", "AUDIO_COLUMNS"]
