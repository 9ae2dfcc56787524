"""Pictures of motion: stick-figure videos, filmstrips, beat and feature plots, HTML reports.

Everything draws with matplotlib's Agg backend (no display, no global pyplot
state) and writes video through ``imageio-ffmpeg`` (whose wheel carries its own
ffmpeg).  Importing :mod:`motionkit` does not import this subpackage; importing
it imports matplotlib.

Conventions: joints are ``(T, J, 3)`` metres, y-up, in SMPL joint order (the
first 22 are the HumanML3D body).  Colours follow HumanML3D's
``plot_3d_motion``: right chains red, left chains blue, spine black.
"""

from .scene import VIEWS, draw_frame, project_to_pixels
from .render import render_motion, render_filmstrip
from .motion_input import MotionToDraw, load_motion, motion_from_array
from .beats_plot import BeatAlignment, beat_alignment, plot_beats
from .features_plot import plot_features

__all__ = [
    "VIEWS",
    "draw_frame",
    "project_to_pixels",
    "render_motion",
    "render_filmstrip",
    "MotionToDraw",
    "load_motion",
    "motion_from_array",
    "BeatAlignment",
    "beat_alignment",
    "plot_beats",
    "plot_features",
]
