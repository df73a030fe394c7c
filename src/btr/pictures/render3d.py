"""Pictures of 3D packings: spheres seen through a camera, and vertical slices.

:func:`render3d` projects the sphere centres with an orthographic or a
perspective camera and draws every sphere as a shaded disk, back to front
(painter's algorithm), in a single
:class:`matplotlib.collections.EllipseCollection`; optionally a second
panel shows the vertical slice ``y = slice_y`` (the circles where that plane
cuts the spheres, drawn like a 2D packing).  Figures are built from
:class:`matplotlib.figure.Figure` with an Agg canvas, so the pyplot state
and the global backend are never touched; files are written with
:func:`btr.pictures.files.save_figure` (atomically).

Coordinates: ``x`` (width), ``y`` (depth), ``z`` (height, vertical, last).
The camera looks at the centre of the container (or of the packing, on an
open floor) from the direction given by ``elevation_deg`` (angle above the
horizontal plane) and ``azimuth_deg`` (angle in the x-y plane from the +x
axis), the convention of matplotlib's ``mplot3d`` (its default view is
elevation 30, azimuth -60: the camera on the +x, -y side).

Every sphere is drawn, including the ones hidden inside the packing (no
visibility culling): the cost grows linearly with N (a PNG of 10^5 spheres
takes a few seconds); ``max_particles`` guards against drawing millions by
accident.
"""

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from .._checks import count, finite, positive_finite
from ..backend.table import CYLINDER
from ..errors import ConfigurationError
from ..packing import Packing
from .files import save_figure
from .render2d import (
    _COLORBAR_STRIP_PT,
    _LEGEND_STRIP_PT,
    _MARGIN_LEFT_PT,
    _MARGIN_RIGHT_PT,
    _MARGIN_TOP_PT,
    _PANEL_GAP_PT,
    _TICK_FONT_PT,
    _TICKS_BELOW_PT,
    _TITLE_PT,
    EDGE_COLOR,
    LINE_COLOR,
    MIN_OUTLINED_DIAMETER_PX,
    _draw_panel,
    _DrawableDisks,
    _overview_window,
    _panel_height,
    _Style,
    key_boxes_below,
)

__all__ = ["COLOR_BY_MODES_3D", "VIEWS", "project", "render3d", "slice_circles"]

#: accepted values of ``view``
VIEWS = ("perspective", "orthographic")

#: accepted values of ``color_by``
COLOR_BY_MODES_3D = ("height", "radius", "order", "none")

#: default bound on the number of spheres drawn (see ``max_particles``)
DEFAULT_MAX_PARTICLES = 1_000_000

#: perspective camera: distance from the scene centre, in radii of the
#: scene's bounding sphere (3: a mild perspective, every sphere in front)
PERSPECTIVE_DISTANCE = 3.0

#: spheres whose diameter on screen is below this (pixels) are drawn flat
MIN_SHADED_DIAMETER_PX = 6.0

#: points of each end circle of a drum's outline
DRUM_OUTLINE_POINTS = 181

FLOOR_COLOR = "0.92"
WALL_COLOR = "0.965"

# shading: (radius fraction, offset towards the light in radii, colour
# factor): a darker rim, the body colour, a highlight towards the upper left
_SHADOW_FACTOR = 0.72
_BODY = (0.78, 0.12)
_HIGHLIGHT = (0.34, 0.36, 0.45)   # radius, offset, blend towards white
_LIGHT_DIRECTION = np.array([-1.0, 1.0]) / math.sqrt(2.0)


def render3d(packing, path=None, *, view="perspective", color_by="height", elevation_deg=25.0,
             azimuth_deg=-60.0, slice_y=None, width_px=1600, dpi=100, shade=True, title=None,
             max_particles=DEFAULT_MAX_PARTICLES):
    """Draw a 3D packing of spheres, and optionally a vertical slice through it.

    Parameters
    ----------
    packing : btr.Packing
        A 3D packing: ``positions`` (N, 3) with the height ``z`` last,
        ``radii`` (N,), ``container`` (open floor, box, periodic box, or a
        drum: its cylinder drawn by its two end circles, dashed, and its
        two silhouette lines along the axis, instead of a floor and walls).
    path : str or os.PathLike, optional
        Picture to write (``.png``, ``.pdf``, ``.svg``, or any format
        matplotlib knows, chosen by the extension), atomically: on any error
        no file is left behind.  Default: only return the figure.
    view : {"perspective", "orthographic"}
        The camera.  ``"orthographic"``: parallel projection, lengths at any
        depth to the same scale.  ``"perspective"``: a pinhole camera at
        ``PERSPECTIVE_DISTANCE`` times the radius of the scene's bounding
        sphere from its centre; a sphere is drawn as a disk (its outline is
        really a slightly elongated ellipse off the axis).
    color_by : {"height", "radius", "order", "none"}
        ``"height"``: height ``z`` of the centre, colormap and colorbar.
        ``"radius"``: radius classes with a legend when there are at most 8
        distinct radii, otherwise a colormap and colorbar (as in 2D).
        ``"order"``: deposition order, colormap and colorbar.  ``"none"``:
        one grey.
    elevation_deg : float
        Angle of the camera above the horizontal plane, degrees, in
        [0, 90] (90: seen from above).
    azimuth_deg : float
        Angle of the camera direction in the x-y plane, degrees from +x
        towards +y (-90: the camera on the -y side, x to the right).
    slice_y : float, optional
        Add a second panel (right of the 3D view) with the vertical slice at
        ``y = slice_y`` (length units): in the x-z plane, the circles of
        radius ``sqrt(R**2 - (y_c - slice_y)**2)`` where the plane cuts the
        spheres, with the floor and the walls (dashed cell edges for a
        periodic box, where the plane also cuts periodic images).
    width_px : int
        Width of the figure in pixels (>= 64); the height follows from the
        aspect ratios of the panels.
    dpi : float
        Dots per inch (sizes of texts and lines; the figure is
        ``width_px / dpi`` inches wide).
    shade : bool
        Give the spheres a darker rim and a highlight (three concentric disks
        per sphere in the same collection); spheres smaller than
        ``MIN_SHADED_DIAMETER_PX`` on screen are always drawn flat.
    title : str, optional
        Title above the panels.
    max_particles : int or None
        Refuse (ConfigurationError) packings of more spheres than this;
        ``None``: no bound.  All spheres are drawn, hidden ones included.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not registered with pyplot).  Its axes are labelled
        ``"3d view"``, ``"slice"`` (with ``slice_y``) and ``"colorbar"``
        (continuous colours).

    Raises
    ------
    btr.ConfigurationError
        An invalid argument: a packing that is not 3D, an unknown ``view``
        or ``color_by``, an elevation outside [0, 90], a slice plane that
        cuts no sphere, more than ``max_particles`` spheres...
    OSError
        The picture could not be written; no file is left behind.

    Examples
    --------
    >>> import numpy as np
    >>> from btr import Box, Packing
    >>> from btr.pictures import render3d
    >>> centres = [[1, 1, 1], [3, 1, 1], [1, 3, 1], [2, 2, 2.5]]
    >>> packing = Packing(centres, np.ones(4), np.full((4, 3), -2),
    ...                   {"container": Box(4.0, 4.0).to_dict()})
    >>> figure = render3d(packing, view="orthographic", slice_y=1.0, width_px=400)
    >>> sorted(ax.get_label() for ax in figure.axes)
    ['3d view', 'colorbar', 'slice']
    """
    if packing.dim != 3:
        raise ConfigurationError(f"render3d draws 3D packings, this one is {packing.dim}D")
    if not isinstance(view, str) or view not in VIEWS:
        raise ConfigurationError(f"unknown view {view!r}; expected 'perspective' or "
                                 "'orthographic'")
    if not isinstance(color_by, str) or color_by not in COLOR_BY_MODES_3D:
        raise ConfigurationError(
            f"unknown color_by {color_by!r}; expected one of "
            + ", ".join(repr(mode) for mode in COLOR_BY_MODES_3D))
    elevation_deg = finite(elevation_deg, "elevation_deg")
    if not 0.0 <= elevation_deg <= 90.0:
        raise ConfigurationError(f"elevation_deg must be in [0, 90], got {elevation_deg:g}")
    azimuth_deg = finite(azimuth_deg, "azimuth_deg")
    width_px = count(width_px, "width_px", minimum=64)
    dpi = positive_finite(dpi, "dpi")
    if max_particles is not None:
        max_particles = count(max_particles, "max_particles", minimum=1)
        if packing.n > max_particles:
            raise ConfigurationError(
                f"the packing has {packing.n} spheres, more than max_particles="
                f"{max_particles}; pass a larger max_particles (or None) to draw them all")
    cut = None
    if slice_y is not None:
        slice_y = finite(slice_y, "slice_y")
        cut = _slice_packing(packing, slice_y)

    style = _HeightStyle(packing, color_by)
    camera = _Camera(packing, view, elevation_deg, azimuth_deg)
    scene = _Scene(packing, camera)
    side_window = _overview_window(cut[0]) if cut is not None else None
    if side_window is not None:
        # the slice panel shows the full height of the packing, not of the cut
        top = max(side_window[3], scene.top + 0.02 * scene.top)
        side_window = (side_window[0], side_window[1], side_window[2], top)

    figure, view_ax, slice_ax, key_boxes = _layout(
        scene.window, side_window, width_px, dpi, title,
        has_legend=bool(style.legend_handles()), has_colorbar=style.has_colorbar)
    _draw_view(view_ax, scene, style, shade)
    view_ax.set_title(f"{view}, elevation {elevation_deg:g}\N{DEGREE SIGN}, "
                      f"azimuth {azimuth_deg:g}\N{DEGREE SIGN}", fontsize=_TICK_FONT_PT + 1)
    if slice_ax is not None:
        slice_packing, origin = cut
        _draw_panel(slice_ax, _DrawableDisks(slice_packing), _SliceStyle(style, origin),
                    side_window, slice_packing)
        slice_ax.set_title(f"vertical slice y = {slice_y:g}", fontsize=_TICK_FONT_PT + 1)
        slice_ax.set_xlabel("x", fontsize=_TICK_FONT_PT + 1, labelpad=1)
        slice_ax.set_ylabel("z", fontsize=_TICK_FONT_PT + 1, labelpad=1)
    style.add_key(figure, view_ax, key_boxes)

    if path is not None:
        save_figure(figure, path, dpi)
    return figure


# ----------------------------------------------------------------------------
# geometry


def project(points, radii, view="orthographic", elevation_deg=25.0, azimuth_deg=-60.0,
            centre=(0.0, 0.0, 0.0), distance=None):
    """Project spheres onto the picture plane of a camera.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Sphere centres (x, y, z), length units.
    radii : array_like, shape (N,)
        Sphere radii (0 for points), length units.
    view : {"orthographic", "perspective"}
    elevation_deg, azimuth_deg : float
        Direction from ``centre`` towards the camera (see :func:`render3d`).
    centre : sequence of 3 floats
        The point the camera looks at; it projects to (0, 0).
    distance : float, optional
        Perspective only: distance of the camera from ``centre`` (length
        units, larger than the distance of any sphere from ``centre`` plus
        its radius).  The picture plane is at that distance, so lengths at
        the depth of ``centre`` keep their scale.

    Returns
    -------
    screen : numpy.ndarray, shape (N, 2)
        Picture coordinates (right, up), length units at the depth of
        ``centre``.
    screen_radii : numpy.ndarray, shape (N,)
        Radii of the disks drawn for the spheres, same units.
    order : numpy.ndarray of int64, shape (N,)
        Painter's order: indices from the farthest sphere to the nearest
        (by centre depth for the orthographic camera, by the power distance
        ``|centre - eye|**2 - R**2`` for the perspective one; either is a
        correct visibility order for spheres that do not overlap).

    Examples
    --------
    >>> screen, screen_radii, order = project([[0, 2, 0], [0, -2, 0]], [1, 1],
    ...                                       elevation_deg=0, azimuth_deg=-90)
    >>> order.tolist()   # the camera is on the -y side: the sphere at y = 2 is behind
    [0, 1]
    >>> bool(np.allclose(screen, 0.0)), screen_radii.tolist()
    (True, [1.0, 1.0])
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    towards_eye, right, up = _basis(elevation_deg, azimuth_deg)
    relative = points - np.asarray(centre, dtype=np.float64)
    if view == "orthographic":
        screen = np.stack([relative @ right, relative @ up], axis=1)
        order = np.argsort(relative @ towards_eye, kind="stable")
        return screen, radii.copy(), order.astype(np.int64)
    if view != "perspective":
        raise ConfigurationError(f"unknown view {view!r}; expected 'perspective' or "
                                 "'orthographic'")
    if distance is None:
        reach = np.sqrt(np.einsum("ij,ij->i", relative, relative)) + radii
        distance = PERSPECTIVE_DISTANCE * max(float(reach.max(initial=0.0)), 1e-300)
    distance = positive_finite(distance, "distance")
    from_eye = relative - distance * towards_eye
    ahead = -(from_eye @ towards_eye)   # depth in front of the eye
    if ahead.size and ahead.min() <= 0.0:
        raise ConfigurationError("the perspective camera is inside the scene; "
                                 "increase the distance")
    power = np.einsum("ij,ij->i", from_eye, from_eye) - radii * radii
    scale = distance / ahead
    screen = np.stack([(from_eye @ right) * scale, (from_eye @ up) * scale], axis=1)
    screen_radii = distance * radii / np.sqrt(np.maximum(power, 1e-300))
    order = np.argsort(-power, kind="stable")
    return screen, screen_radii, order.astype(np.int64)


def slice_circles(positions, radii, slice_y, period_y=None):
    """The circles where the plane ``y = slice_y`` cuts spheres.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Sphere centres (x, y, z), length units.
    radii : array_like, shape (N,)
        Sphere radii, length units.
    slice_y : float
        Position of the vertical plane, length units.
    period_y : float, optional
        Period in y (periodic box): the plane cuts the nearest image.

    Returns
    -------
    indices : numpy.ndarray of int64, shape (M,)
        Increasing indices of the spheres cut (tangent planes excluded).
    centres : numpy.ndarray, shape (M, 2)
        Circle centres (x, z), length units.
    circle_radii : numpy.ndarray, shape (M,)
        ``sqrt(R**2 - dy**2)``, length units.

    Examples
    --------
    >>> indices, centres, circle_radii = slice_circles(
    ...     [[0, 0, 1], [3, 0.6, 1], [6, 2, 1]], [1, 1, 1], 0.0)
    >>> indices.tolist(), centres.tolist(), circle_radii.round(3).tolist()
    ([0, 1], [[0.0, 1.0], [3.0, 1.0]], [1.0, 0.8])
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    dy = positions[:, 1] - float(slice_y)
    if period_y is not None:
        dy = dy - period_y * np.round(dy / period_y)
    inside = np.abs(dy) < radii
    indices = np.flatnonzero(inside).astype(np.int64)
    circle_radii = np.sqrt(radii[indices] ** 2 - dy[indices] ** 2)
    return indices, positions[indices][:, [0, 2]], circle_radii


def _basis(elevation_deg, azimuth_deg):
    """Unit vectors (towards the eye, picture right, picture up), world frame."""
    elevation = math.radians(elevation_deg)
    azimuth = math.radians(azimuth_deg)
    towards_eye = np.array([math.cos(elevation) * math.cos(azimuth),
                            math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
    right = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    up = np.cross(towards_eye, right)
    return towards_eye, right, up


class _Camera:
    """The camera of a picture: looks at the centre of the container's box
    (x, y extents of the container or of the spheres, z from 0 to the top)."""

    def __init__(self, packing, view, elevation_deg, azimuth_deg):
        self.view = view
        self.elevation_deg = elevation_deg
        self.azimuth_deg = azimuth_deg
        self.bounds = _scene_bounds(packing)   # (3, 2): min, max per axis
        self.centre = self.bounds.mean(axis=1)
        half_diagonal = 0.5 * float(np.linalg.norm(self.bounds[:, 1] - self.bounds[:, 0]))
        rmax = float(packing.radii.max(initial=0.0))
        self.distance = PERSPECTIVE_DISTANCE * max(half_diagonal + rmax, 1e-12)
        self.towards_eye, _, _ = _basis(elevation_deg, azimuth_deg)
        self.eye = self.centre + self.distance * self.towards_eye

    def project(self, points, radii=None):
        """(screen (N, 2), screen radii (N,), painter's order (N,))."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        radii = np.zeros(len(points)) if radii is None else radii
        return project(points, radii, self.view, self.elevation_deg, self.azimuth_deg,
                       self.centre, self.distance if self.view == "perspective" else None)


def _scene_bounds(packing):
    """(3, 2) array: [min, max] of x, y, z of the container's drawn box."""
    container = packing.container.for_dim(3)
    positions, radii = packing.positions, packing.radii
    if packing.n:
        low = (positions - radii[:, None]).min(axis=0)
        high = (positions + radii[:, None]).max(axis=0)
    else:
        low, high = np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0])
    bounds = np.stack([low, high], axis=1)
    extent = container.lateral_extent(3)
    if extent is not None:
        bounds[:2] = extent
        if not packing.n:
            bounds[2, 1] = 0.25 * float(np.ptp(bounds[:2], axis=1).max())
    else:   # unbounded floor: a margin of a few radii around the spheres
        pad = 2.0 * float(radii.max(initial=0.5))
        bounds[:2, 0] -= pad
        bounds[:2, 1] += pad
    bounds[2, 0] = 0.0
    drum = _drum_wall(container)
    if drum is not None:   # the whole drum, as in 2D
        bounds[2, 1] = max(bounds[2, 1], drum.centre_height + drum.radius)
    bounds[2, 1] = max(bounds[2, 1], 1e-12 * float(np.ptp(bounds[:2], axis=1).max()))
    return bounds


def _drum_wall(container):
    """The container's cylindrical wall (a drum's, axis along y), or None."""
    for wall in container.boundaries(3):
        if wall.kind == CYLINDER:
            return wall
    return None


class _Scene:
    """What the 3D panel draws, in picture coordinates: the spheres in
    painter's order, the floor and the back walls (or cell edges)."""

    def __init__(self, packing, camera):
        container = packing.container.for_dim(3)
        periods = container.periods(3)
        # periodic cells are drawn with dashed, unfilled edges
        self.periodic = container.periodic
        screen, screen_radii, order = camera.project(packing.positions, packing.radii)
        self.order = order                  # packing indices, far to near
        self.screen = screen[order]         # (N, 2)
        self.screen_radii = screen_radii[order]
        (x0, x1), (y0, y1), (_, z1) = camera.bounds
        self.top = float(z1)
        floor = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
        eye = camera.eye if camera.view == "perspective" else camera.centre + \
            1e9 * camera.towards_eye
        # the walls whose inside faces the camera are drawn behind the spheres
        self.walls = []
        self.wall_labels = []
        #: a drum's outline: (screen polyline (M, 2), in front of the spheres,
        #: dashed, label)
        self.drum_lines = []
        drum = _drum_wall(container)
        if drum is not None:
            # no floor and no flat walls: the cylinder instead
            self.floor = None
            self.drum_lines = _drum_outline(drum, (y0, y1), eye, camera)
        else:
            self.floor = camera.project(floor)[0]
        if container.bounded and drum is None:
            # the faces of the lateral extent: a wall where walls bound the
            # axis, a periodic edge where it repeats
            inset = container.inset(3)
            candidates = [(0, eye[0] > x0, [0, 3]), (0, eye[0] < x1, [1, 2]),
                          (1, eye[1] > y0, [0, 1]), (1, eye[1] < y1, [3, 2])]
            for axis, seen_inside, (a, b) in candidates:
                if seen_inside and (inset[axis] or periods[axis] > 0):
                    corners = np.array([floor[a], floor[b], floor[b] + [0, 0, z1],
                                        floor[a] + [0, 0, z1]])
                    self.walls.append(camera.project(corners)[0])
                    self.wall_labels.append("wall" if inset[axis] else "periodic edge")
        points = ([] if self.floor is None else [self.floor]) + self.walls + \
            [line for line, _, _, _ in self.drum_lines]
        low = np.min([p.min(axis=0) for p in points], axis=0)
        high = np.max([p.max(axis=0) for p in points], axis=0)
        if len(self.screen):
            low = np.minimum(low, (self.screen - self.screen_radii[:, None]).min(axis=0))
            high = np.maximum(high, (self.screen + self.screen_radii[:, None]).max(axis=0))
        span = max(float((high - low).max()), 1e-12)
        pad = 0.02 * span
        self.window = (low[0] - pad, high[0] + pad, low[1] - pad, high[1] + pad)


# ----------------------------------------------------------------------------
# colours


class _HeightStyle(_Style):
    """The 2D colours and keys (radius classes, order, none), plus
    ``"height"``: the height of the centre on a colormap."""

    def __init__(self, packing, color_by):
        super().__init__(packing, "none" if color_by == "height" else color_by, False)
        if color_by == "height" and packing.n:
            heights = packing.positions[:, 2]
            low, high = float(heights.min()), float(heights.max())
            if high <= low:
                low, high = low - 0.5, high + 0.5
            self.values = heights
            self.norm = Normalize(low, high)
            self.colorbar_label = "height of the centre"


class _SliceStyle:
    """The colours of the 3D view for the slice circles (circle ``k`` is
    the cut of sphere ``origin[k]``)."""

    highlight_surface = False

    def __init__(self, style, origin):
        self.style = style
        self.origin = origin

    def face_colors(self, indices):
        return self.style.face_colors(self.origin[indices])


def _slice_packing(packing, slice_y):
    """(2D Packing of the cut circles in the x-z plane with the packing's
    container, index of each circle's sphere), or ConfigurationError when
    the plane cuts no sphere."""
    container = packing.container
    period_y = float(container.for_dim(3).periods(3)[1])
    period_y = period_y if period_y > 0 else None
    origin, centres, circle_radii = slice_circles(packing.positions, packing.radii, slice_y,
                                                  period_y)
    if origin.size == 0:
        if packing.n:
            y = packing.positions[:, 1]
            where = f" (sphere centres span y = {y.min():g} to {y.max():g})"
        else:
            where = " (the packing is empty)"
        raise ConfigurationError(f"the slice plane y = {slice_y:g} cuts no sphere{where}")
    cut = Packing(centres, circle_radii, np.full(centres.shape, -1, dtype=np.int64),
                  {"container": container.to_dict()})
    return cut, origin


# ----------------------------------------------------------------------------
# drawing


def _draw_view(ax, scene, style, shade):
    """The 3D panel: floor and back walls, then the spheres back to front."""
    x0, x1, y0, y1 = scene.window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_axis_off()
    fill = not scene.periodic
    if scene.floor is not None:
        ax.add_patch(Polygon(scene.floor, closed=True, facecolor=FLOOR_COLOR if fill else "none",
                             edgecolor=LINE_COLOR, linewidth=0.8,
                             linestyle="--" if scene.periodic else "-", zorder=1, label="floor"))
    for line, in_front, dashed, label in scene.drum_lines:
        ax.add_line(Line2D(line[:, 0], line[:, 1], color=LINE_COLOR,
                           linewidth=0.6 if dashed else 0.9, linestyle="--" if dashed else "-",
                           zorder=3 if in_front else 1, label=label))
    for wall, label in zip(scene.walls, scene.wall_labels):
        edge = label == "periodic edge"
        ax.add_patch(Polygon(wall, closed=True, facecolor="none" if edge else WALL_COLOR,
                             edgecolor=LINE_COLOR, linewidth=0.6, linestyle="--" if edge else "-",
                             zorder=1, label=label))
    if not len(scene.screen):
        return None

    colors = style.face_colors(scene.order)
    px_per_unit = _px_per_unit(ax, scene.window)
    diameter_px = 2.0 * float(np.median(scene.screen_radii)) * px_per_unit
    outline_px = min(1.0, 0.08 * diameter_px) if diameter_px >= MIN_OUTLINED_DIAMETER_PX else 0.0
    points_per_px = 72.0 / ax.figure.dpi
    edge = to_rgba(EDGE_COLOR)
    if shade and diameter_px >= MIN_SHADED_DIAMETER_PX:
        layers = _shaded_layers(scene.screen, scene.screen_radii, colors)
        centres, radii, face = layers
        n = len(scene.screen)
        edges = np.zeros((3 * n, 4))
        edges[0::3] = edge
        widths = np.zeros(3 * n)
        widths[0::3] = outline_px * points_per_px
    else:
        centres, radii, face = scene.screen, scene.screen_radii, colors
        edges = np.tile(edge, (len(centres), 1))
        widths = outline_px * points_per_px
    diameters = 2.0 * radii
    collection = EllipseCollection(
        diameters, diameters, 0.0, units="xy", offsets=centres, offset_transform=ax.transData,
        facecolors=face, edgecolors=edges, linewidths=widths, antialiased=True, zorder=2,
        label="spheres")
    ax.add_collection(collection, autolim=False)
    return collection


def _drum_outline(drum, y_range, eye, camera):
    """A drum's outline in 3D pictures: the circles where the periodic cell
    ends (y0 and y1, dashed; the one nearer the camera in front of the
    spheres) and the two lines along the axis where the camera sees the
    cylinder edge-on (its silhouette, solid).

    Args:
        drum: the :class:`~btr.containers.Cylinder` wall (axis along y).
        y_range: (y0, y1), the cell along the axis, length units.
        eye: (3,) the camera position (far away for an orthographic camera).
        camera: the :class:`_Camera`.

    Returns:
        list of (screen polyline (M, 2), in front, dashed, label).
    """
    y0, y1 = (float(value) for value in y_range)
    angles = np.linspace(0.0, 2.0 * np.pi, DRUM_OUTLINE_POINTS)
    lines = []
    near_y = y0 if eye[1] < 0.5 * (y0 + y1) else y1
    for y in (y0, y1):
        rim = np.column_stack([drum.centre_x + drum.radius * np.cos(angles), np.full_like(angles, y),
                               drum.centre_height + drum.radius * np.sin(angles)])
        lines.append((camera.project(rim)[0], y == near_y, True, "drum end"))
    # silhouette: the wall's normal (cos t, 0, sin t) at the angle t is
    # perpendicular to the line of sight from the eye
    ex, ez = eye[0] - drum.centre_x, eye[2] - drum.centre_height
    reach = math.hypot(ex, ez)
    if reach > drum.radius:
        towards = math.atan2(ez, ex)
        spread = math.acos(drum.radius / reach)
        for angle in (towards - spread, towards + spread):
            x = drum.centre_x + drum.radius * math.cos(angle)
            z = drum.centre_height + drum.radius * math.sin(angle)
            ends = camera.project(np.array([[x, y0, z], [x, y1, z]]))[0]
            lines.append((ends, True, False, "drum wall"))
    return lines


def _shaded_layers(centres, radii, colors):
    """Three concentric disks per sphere, interleaved so that one
    collection keeps the painter's order: (centres (3N, 2), radii (3N,),
    colours (3N, 4))."""
    n = len(centres)
    body_radius, body_offset = _BODY
    light_radius, light_offset, light_blend = _HIGHLIGHT
    out_centres = np.empty((3 * n, 2))
    out_radii = np.empty(3 * n)
    out_colors = np.empty((3 * n, 4))
    out_centres[0::3] = centres
    out_centres[1::3] = centres + body_offset * radii[:, None] * _LIGHT_DIRECTION
    out_centres[2::3] = centres + light_offset * radii[:, None] * _LIGHT_DIRECTION
    out_radii[0::3] = radii
    out_radii[1::3] = body_radius * radii
    out_radii[2::3] = light_radius * radii
    out_colors[0::3] = colors
    out_colors[0::3, :3] *= _SHADOW_FACTOR
    out_colors[1::3] = colors
    out_colors[2::3] = colors
    out_colors[2::3, :3] += light_blend * (1.0 - colors[:, :3])
    return out_centres, out_radii, out_colors


def _px_per_unit(ax, window):
    """Pixels per picture length unit in ``ax`` (equal scales)."""
    x0, x1, y0, y1 = window
    box = ax.get_position()
    figure_width_px, figure_height_px = ax.figure.bbox.size
    return min(box.width * figure_width_px / (x1 - x0),
               box.height * figure_height_px / (y1 - y0))


# ----------------------------------------------------------------------------
# figure layout


def _layout(view_window, slice_window, width_px, dpi, title, *, has_legend, has_colorbar):
    """New figure: the 3D panel (left) and the slice panel (right, if
    ``slice_window``), each at equal scales, above the legend and colorbar
    strips.  Returns ``(figure, view_ax, slice_ax or None, key_boxes)``."""
    px = dpi / 72.0
    edge = _MARGIN_RIGHT_PT * px
    ticks_left = _MARGIN_LEFT_PT * px if slice_window is not None else 0.0
    gap = _PANEL_GAP_PT * px if slice_window is not None else 0.0
    if 2.0 * edge + ticks_left + gap > 0.5 * width_px:   # a narrow picture
        shrink = 0.5 * width_px / (2.0 * edge + ticks_left + gap)
        edge, ticks_left, gap = edge * shrink, ticks_left * shrink, gap * shrink
    usable = width_px - 2.0 * edge - ticks_left - gap
    panel_width = usable / 2.0 if slice_window is not None else usable
    max_height = 2.0 * width_px
    height_of = [_panel_height(view_window, panel_width, max_height)]
    if slice_window is not None:
        height_of.append(_panel_height(slice_window, panel_width, max_height))
    panel_height = max(height_of)

    top_margin = (_MARGIN_TOP_PT + (_TITLE_PT if title else 0.0)) * px
    caption = (_TICK_FONT_PT + 6.0) * px
    below = _TICKS_BELOW_PT * px if slice_window is not None else 0.3 * _TICKS_BELOW_PT * px
    legend_height = _LEGEND_STRIP_PT * px if has_legend else 0.0
    colorbar_height = _COLORBAR_STRIP_PT * px if has_colorbar else 0.0
    height_px = int(np.ceil(top_margin + caption + panel_height + below + legend_height
                            + colorbar_height))

    figure = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(figure)

    def fractions(x, y_top, w, h):
        return [x / width_px, 1.0 - (y_top + h) / height_px, w / width_px, h / height_px]

    if title:
        figure.text(0.5, 1.0 - (_MARGIN_TOP_PT * px) / height_px, title, ha="center",
                    va="top", fontsize=_TICK_FONT_PT + 4)
    cursor = top_margin + caption
    view_ax = figure.add_axes(fractions(edge, cursor, panel_width, panel_height),
                              label="3d view")
    view_ax.set_anchor("C")
    slice_ax = None
    if slice_window is not None:
        slice_ax = figure.add_axes(
            fractions(edge + panel_width + gap + ticks_left, cursor, panel_width, panel_height),
            label="slice")
        slice_ax.set_anchor("C")
    cursor += panel_height + below
    key_boxes = key_boxes_below(fractions, cursor, edge, width_px - 2.0 * edge, width_px,
                                has_legend and legend_height, has_colorbar and colorbar_height)
    return figure, view_ax, slice_ax, key_boxes
