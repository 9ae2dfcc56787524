"""Moved to :mod:`motionkit.synthetic` (synthetic data is not a converter); kept for existing imports."""

from ..synthetic import DEMO_MUSIC_IDS, click_track, make_aist_corpus, synthesize_dance, write_wav

__all__ = ["synthesize_dance", "click_track", "write_wav", "make_aist_corpus", "DEMO_MUSIC_IDS"]
