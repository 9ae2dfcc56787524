"""``motionkit plot features``: the 263 HumanML3D channels (or 251 KIT-ML / 623 body + hands) as one heat map,
grouped by the layout of their skeleton (:func:`motionkit.features.layout`)."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..features.layout import HML263_DIM, layout
from ..skeleton_spec import SPECS, spec_for_dim

__all__ = ["standardised_channels", "plot_features"]


_DIMS = tuple(spec.dim for spec in SPECS.values())


def standardised_channels(features, mean=None, std=None) -> np.ndarray:
    """``(T, 263)`` features (or 251 / 623) as z-scores: with the dataset's ``Mean.npy`` /
    ``Std.npy`` when given (a broken conversion stands out against the corpus), else per
    channel over the clip (a constant channel becomes 0)."""
    from ..util import valid_numeric

    features = valid_numeric(features, name="features").astype(np.float64)
    if features.ndim != 2 or features.shape[1] not in _DIMS:
        raise ParameterError(f"features must have shape (T, {HML263_DIM}) (or (T, 251) KIT-ML, (T, 623) "
                             f"body + hands), got {features.shape}")
    dim = features.shape[1]
    if (mean is None) != (std is None):
        raise ParameterError("give both mean and std, or neither")
    if mean is None:
        mean, std = features.mean(axis=0), features.std(axis=0)
    mean = valid_numeric(mean, name="mean").astype(np.float64)
    std = valid_numeric(std, name="std").astype(np.float64)
    if mean.shape != (dim,) or std.shape != (dim,):
        raise ParameterError(f"mean and std must have shape ({dim},), got {mean.shape} and {std.shape}")
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(std > 1e-8, (features - mean) / np.where(std > 1e-8, std, 1.0), 0.0)
    return z


def plot_features(features, *, mean=None, std=None, fps: float = 20.0, title: str = "", limit: float = 3.0):
    """Heat map (channels down, time across) of :func:`standardised_channels`, clipped to
    ``+-limit``; one band per group of the features' layout (:data:`motionkit.features.HML263_LAYOUT`
    for 263), labelled on the left; for the body + hands a dotted line inside each joint group
    marks where the fingers start.  NaN / inf channels are drawn black.  Returns a Figure (Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    z = standardised_channels(features, mean, std)
    spec = spec_for_dim(z.shape[1])
    figure = Figure(figsize=(11.0, 6.5), dpi=100)
    FigureCanvasAgg(figure)
    ax = figure.add_axes([0.2, 0.09, 0.72, 0.83])
    cmap = _colormap()
    duration = z.shape[0] / float(fps)
    image = ax.imshow(np.ma.masked_invalid(z.T), aspect="auto", cmap=cmap, vmin=-limit, vmax=limit,
                      interpolation="nearest", extent=(0.0, duration, spec.dim, 0))
    image.set_gid("channels")
    label_at = -np.inf
    _mark_fingers(ax, spec)
    for name, group in layout(spec).items():
        ax.axhline(group.start, color="black", lw=0.8)
        # The three root groups span 4 channels: stack their labels instead of overprinting them.
        label_at = max((group.start + group.stop) / 2, label_at + 7.0 * spec.dim / HML263_DIM)
        ax.text(-0.01, label_at, f"{name} [{group.start}:{group.stop}]",
                transform=ax.get_yaxis_transform(), ha="right", va="center", fontsize=8)
    ax.set_yticks([])
    ax.set_xlabel("time (s)")
    colour_ax = figure.add_axes([0.935, 0.09, 0.015, 0.83])
    figure.colorbar(image, cax=colour_ax, label="z-score (clipped)")
    reference = "dataset Mean/Std" if mean is not None else "per-channel over the clip"
    figure.suptitle(f"{title + ' — ' if title else ''}{spec.dim} channels ({spec.name}), z-scored with {reference}",
                    fontsize=10)
    return figure


def _mark_fingers(ax, spec) -> None:
    """Dotted lines where the finger joints (joint 22 on) start inside the RIC, rotation and velocity groups."""
    if spec.n_joints <= 22:
        return
    groups = layout(spec)
    for name, width, first in (("ric_positions", 3, 21), ("rotations_6d", 6, 21), ("local_velocities", 3, 22)):
        ax.axhline(groups[name].start + width * first, color="black", lw=0.8, ls=":")


def _colormap():
    from matplotlib import colormaps

    return colormaps["RdBu_r"].with_extremes(bad="black")
