"""A y-up 3-D stick-figure scene whose artists are updated in place, frame after frame.

Matplotlib's 3-D axes are z-up; a motion point ``(x, y, z)`` (y-up) is drawn at
``(x, -z, y)``, a proper rotation (determinant +1), so left and right are never
mirrored.  The camera is one of :data:`VIEWS`, relative to the facing direction
of the first motion on its first frame (HumanML3D's rule: forward =
up x (right hip - left hip + right shoulder - left shoulder)), so ``"front"``
looks at the dancer's face whatever the data's heading.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ParameterError

__all__ = ["VIEWS", "CHAIN_COLOURS", "Scene", "build_scene", "draw_frame", "project_to_pixels", "facing_azimuth"]

#: Camera presets: (elevation in degrees, azimuth offset from the front in degrees).
VIEWS = {
    "front": (12.0, 0.0),
    "back": (12.0, 180.0),
    "left": (12.0, 90.0),
    "right": (12.0, -90.0),
    "iso": (22.0, 40.0),
    "top": (89.0, 0.0),
}
#: HumanML3D ``plot_3d_motion`` colours of its five chains: right leg, left leg,
#: spine, right arm, left arm.
CHAIN_COLOURS = ("#d62728", "#1f3fbf", "#202020", "#d62728", "#1f3fbf")
CHAIN_WIDTHS = (4.0, 4.0, 4.0, 3.0, 3.0)
#: Chains after the five body chains (the fingers of the body + hands skeleton): a lighter shade of
#: their side's colour (a chain from the left wrist is left), thin.
FINGER_COLOURS = {"left": "#6f86e0", "right": "#e87b7c"}
FINGER_WIDTH = 1.5
CONTACT_COLOUR = "#ffb000"
TRAJECTORY_COLOUR = "#2a9d8f"
OVERLAY_COLOUR = "#8a2be2"
#: Foot joints of the four HumanML3D contact channels (left ankle, left toe, right ankle, right toe).
FOOT_JOINTS = np.array([7, 10, 8, 11])


def to_axes(points: np.ndarray) -> np.ndarray:
    """y-up motion coordinates ``(..., 3)`` to matplotlib's z-up axes ``(x, -z, y)``."""
    points = np.asarray(points)
    return np.stack([points[..., 0], -points[..., 2], points[..., 1]], axis=-1)


def facing_azimuth(joints: np.ndarray, face_joints=(2, 1, 17, 16)) -> float:
    """Matplotlib azimuth (degrees) of a camera in front of frame 0 of ``joints`` (T, J>=18, 3).

    ``face_joints``: (right hip, left hip, right shoulder, left shoulder), a
    spec's ``face_joints``.
    """
    r_hip, l_hip, r_shoulder, l_shoulder = face_joints
    frame = np.asarray(joints[0], dtype=np.float64)
    across = (frame[r_hip] - frame[l_hip]) + (frame[r_shoulder] - frame[l_shoulder])
    forward = np.cross([0.0, 1.0, 0.0], across)
    if np.hypot(forward[0], forward[2]) < 1e-9:
        return -90.0  # degenerate pose: HumanML3D's canonical +z
    x, y = forward[0], -forward[2]
    return float(np.degrees(np.arctan2(y, x)))


@dataclass
class Panel:
    """The artists of one motion, updated in place by :meth:`Scene.show`."""

    ax: object
    motion: object
    chains: list
    contacts: object
    trajectory: object
    overlay: object
    counter: object
    title: object
    root_floor: np.ndarray = field(default=None)

    def moving(self) -> list:
        """The artists that change from frame to frame, in drawing order."""
        extra = [] if self.overlay is None else [self.overlay]
        return [self.trajectory, *self.chains, self.contacts, *extra, self.counter]


@dataclass
class Scene:
    """A figure with one panel per motion, a shared clock and one camera."""

    figure: object
    canvas: object
    panels: list
    fps: float
    frames: int

    def show(self, frame: int) -> None:
        """Update every panel's artists to ``frame`` (a shorter motion holds its last frame)."""
        for panel in self.panels:
            _update_panel(panel, frame, self.fps, self.frames)

    background: object = None

    def rgba(self, frame: int) -> memoryview:
        """Draw ``frame`` and return the canvas's RGBA buffer (height, width, 4).

        The camera never moves, so the static part (floor, titles) is drawn once
        and kept as a background; each frame restores it and draws only the
        moving artists (matplotlib's blitting), about 5x faster than a full draw.
        """
        if self.background is None:
            self.canvas.draw()  # moving artists are "animated": left out of the full draw
            self.background = self.canvas.copy_from_bbox(self.figure.bbox)
        self.show(frame)
        self.canvas.restore_region(self.background)
        for panel in self.panels:
            for artist in panel.moving():
                panel.ax.draw_artist(artist)
        return self.canvas.buffer_rgba()


def _update_panel(panel: Panel, frame: int, fps: float, total: int) -> None:
    motion = panel.motion
    t = min(frame, motion.joints.shape[0] - 1)
    pose = to_axes(motion.joints[t])
    for line, chain in zip(panel.chains, motion.spec.kinematic_chain):
        points = pose[list(chain)]
        line.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
    feet = pose[_foot_joints(motion.spec)[motion.contacts[t]]]
    panel.contacts.set_data_3d(feet[:, 0], feet[:, 1], feet[:, 2])
    path = panel.root_floor[: t + 1]
    panel.trajectory.set_data_3d(path[:, 0], path[:, 1], path[:, 2])
    if panel.overlay is not None:
        points = to_axes(motion.overlay[min(t, motion.overlay.shape[0] - 1)])
        panel.overlay.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
    panel.counter.set_text(f"frame {t + 1}/{motion.joints.shape[0]}  {frame / fps:.2f} s")


def _foot_joints(spec) -> np.ndarray:
    """Joints of the four contact channels of ``spec`` (HumanML3D: :data:`FOOT_JOINTS`)."""
    return np.array(tuple(spec.left_foot) + tuple(spec.right_foot))


def _chain_style(spec, index: int) -> tuple:
    """(colour, width) of chain ``index`` of ``spec``: HumanML3D's five body colours, then the fingers."""
    if index < len(CHAIN_COLOURS):
        return CHAIN_COLOURS[index], CHAIN_WIDTHS[index]
    side = spec.joint_names[spec.kinematic_chain[index][1]].split("_", 1)[0]
    return FINGER_COLOURS.get(side, "#808080"), FINGER_WIDTH


def _shared_limits(motions) -> tuple[np.ndarray, np.ndarray, float]:
    points = np.concatenate([to_axes(m.joints).reshape(-1, 3) for m in motions])
    low, high = points.min(axis=0), points.max(axis=0)
    floor = float(low[2])
    pad = 0.15
    low, high = low - pad, high + pad
    low[2] = floor  # the floor is the lowest point of any motion
    return low, high, floor


def _floor_grid(ax, low, high, floor, step: float = 0.5) -> None:
    xs = np.arange(np.floor(low[0] / step) * step, high[0] + step, step)
    ys = np.arange(np.floor(low[1] / step) * step, high[1] + step, step)
    for x in xs:
        ax.plot([x, x], [ys[0], ys[-1]], [floor, floor], color="#c8c8c8", lw=0.8, zorder=0)
    for y in ys:
        ax.plot([xs[0], xs[-1]], [y, y], [floor, floor], color="#c8c8c8", lw=0.8, zorder=0)


def _make_panel(ax, motion, low, high, floor, elev, azim, font: float) -> Panel:
    _floor_grid(ax, low, high, floor)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(high - low), zoom=1.25)  # one metre is the same length on every axis
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    root = to_axes(motion.joints[:, 0])
    root[:, 2] = floor
    traj = ax.plot([], [], [], color=TRAJECTORY_COLOUR, lw=1.5)[0]
    chains = [ax.plot([], [], [], color=colour, lw=width, solid_capstyle="round")[0]
              for colour, width in (_chain_style(motion.spec, k) for k in range(len(motion.spec.kinematic_chain)))]
    contacts = ax.plot([], [], [], ls="none", marker="o", ms=9, mfc=CONTACT_COLOUR, mec="#805000")[0]
    overlay = None
    if motion.overlay is not None:
        overlay = ax.plot([], [], [], ls="none", marker="x", ms=5, mew=1.5, color=OVERLAY_COLOUR)[0]
    title = ax.text2D(0.5, 0.99, _wrap(motion.title), transform=ax.transAxes, ha="center", va="top", fontsize=font + 1)
    counter = ax.text2D(0.02, 0.02, "", transform=ax.transAxes, fontsize=font, family="monospace")
    panel = Panel(ax, motion, chains, contacts, traj, overlay, counter, title, root)
    for artist in panel.moving():
        artist.set_animated(True)
    return panel


def _wrap(text: str, width: int = 48) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width)[:3])


def build_scene(motions, *, fps: float = 20.0, view: str = "iso", columns=None, panel_pixels: int = 480) -> Scene:
    """A :class:`Scene` of ``motions`` (sequence of :class:`MotionToDraw`) side by side.

    ``panel_pixels`` is rounded to a multiple of 16 (the H.264 macro block), so
    frames go to the encoder unscaled.  All panels share the axis limits and the
    camera.
    """
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3-D projection)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if view not in VIEWS:
        raise ParameterError(f"view must be one of {sorted(VIEWS)}, got {view!r}")
    motions = list(motions)
    if not motions:
        raise ParameterError("nothing to draw: no motions given")
    columns = min(len(motions), 4) if columns is None else int(columns)
    if columns < 1:
        raise ParameterError(f"columns must be a positive int, got {columns}")
    rows = -(-len(motions) // columns)
    side = max(16, int(round(panel_pixels / 16)) * 16)
    dpi = 100
    figure = Figure(figsize=(columns * side / dpi, rows * side / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(figure)
    figure.subplots_adjust(left=0, right=1, bottom=0, top=1, wspace=0.0, hspace=0.0)
    low, high, floor = _shared_limits(motions)
    elev, offset = VIEWS[view]
    azim = facing_azimuth(motions[0].joints, motions[0].spec.face_joints) + offset
    panels = [
        _make_panel(figure.add_subplot(rows, columns, i + 1, projection="3d"), m, low, high, floor, elev, azim,
                    font=max(5.0, 9.0 * side / 480))
        for i, m in enumerate(motions)
    ]
    frames = max(m.joints.shape[0] for m in motions)
    return Scene(figure=figure, canvas=canvas, panels=panels, fps=float(fps), frames=frames)


def draw_frame(motions, frame: int = 0, **options) -> Scene:
    """Build a scene, show ``frame`` and draw it; the returned scene's canvas holds the picture."""
    scene = build_scene(motions, **options)
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < scene.frames:
        raise ParameterError(f"frame must be an integer in [0, {scene.frames}), got {frame!r}")
    scene.rgba(int(frame))
    return scene


def project_to_pixels(scene: Scene, panel: int, points) -> np.ndarray:
    """Pixel coordinates ``(N, 2)`` (x right, y **down**, as in the RGBA buffer) of
    y-up motion points ``(N, 3)`` in panel ``panel`` of a drawn scene."""
    from mpl_toolkits.mplot3d import proj3d

    from ..util import valid_numeric

    if isinstance(panel, bool) or not isinstance(panel, (int, np.integer)) or not 0 <= panel < len(scene.panels):
        raise ParameterError(f"panel must be an integer in [0, {len(scene.panels)}), got {panel!r}")
    points = valid_numeric(points, name="points").astype(np.float64)
    if points.ndim == 0 or points.shape[-1] != 3 or not np.all(np.isfinite(points)):
        raise ParameterError(f"points must be finite (..., 3) positions, got shape {points.shape}")
    ax = scene.panels[panel].ax
    p = to_axes(points.reshape(-1, 3))
    x, y, _ = proj3d.proj_transform(p[:, 0], p[:, 1], p[:, 2], ax.get_proj())
    display = ax.transData.transform(np.column_stack([x, y]))
    height = scene.canvas.get_width_height()[1]
    return np.column_stack([display[:, 0], height - display[:, 1]])
