"""One entry point for pictures of 2D and 3D packings."""
from ..errors import ConfigurationError
from .render2d import render2d
from .render3d import DEFAULT_MAX_PARTICLES, render3d

#: default colours of :func:`render` by the packing's dimension
DEFAULT_COLOR_BY = {2: "radius", 3: "height"}

#: default camera of :func:`render` for 3D packings (as :func:`render3d`)
DEFAULT_CAMERA = {"view": "perspective", "elevation_deg": 25.0, "azimuth_deg": -60.0}


def render(packing, path=None, *, color_by=None, width_px=1600, dpi=100, title=None,
           highlight_surface=False, window=None, closeups=None, ax=None, view=None,
           elevation_deg=None, azimuth_deg=None, slice_y=None, shade=None,
           max_particles=DEFAULT_MAX_PARTICLES, raster=None):
    """Draw a packing, disks (2D) or spheres through a camera (3D), and
    optionally save the picture.

    2D packings go to :func:`~btr.pictures.render2d.render2d`, 3D packings to
    :func:`~btr.pictures.render3d.render3d`; each takes the options of its
    own dimension, and an option of the other one is refused.

    Parameters
    ----------
    packing : btr.Packing
        A 2D or 3D packing.
    path : str or os.PathLike, optional
        Picture to write (written atomically: on any error no file is left
        behind); default: only return the figure.
    color_by : str, optional
        2D: ``"radius"`` (default), ``"order"`` or ``"none"``; 3D also
        ``"height"`` (the default in 3D).
    width_px, dpi, title
        Figure width in pixels, dots per inch, title (both dimensions).
    highlight_surface, window, closeups, ax, raster
        2D only: see :func:`~btr.pictures.render2d.render2d`.
    view, elevation_deg, azimuth_deg, slice_y, shade, max_particles
        3D only: see :func:`~btr.pictures.render3d.render3d` (defaults: a
        perspective camera at elevation 25 and azimuth -60 degrees, shaded,
        at most ``DEFAULT_MAX_PARTICLES`` spheres).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (not registered with pyplot).

    Raises
    ------
    btr.ConfigurationError
        An option of the other dimension (e.g. ``view`` for a 2D packing),
        or an invalid option of the renderer.

    Examples
    --------
    >>> import numpy as np
    >>> from btr import Box, Packing
    >>> from btr.pictures import render
    >>> spheres = Packing([[1, 1, 1], [3, 1, 1]], np.ones(2), np.full((2, 3), -2),
    ...                   {"container": Box(4.0, 2.0).to_dict()})
    >>> sorted(ax.get_label() for ax in render(spheres, width_px=300).axes)
    ['3d view', 'colorbar']
    >>> render(spheres, window=(0, 4, 0, 2))
    Traceback (most recent call last):
    ...
    btr.errors.ConfigurationError: window is for 2D packings
    """
    given_2d = [name for name, value in (("highlight_surface", highlight_surface or None),
                                         ("window", window), ("closeups", closeups),
                                         ("ax", ax), ("raster", raster)) if value is not None]
    given_3d = [name for name, value in (("view", view), ("elevation_deg", elevation_deg),
                                         ("azimuth_deg", azimuth_deg), ("slice_y", slice_y),
                                         ("shade", shade)) if value is not None]
    if max_particles != DEFAULT_MAX_PARTICLES:
        given_3d.append("max_particles")
    if packing.dim == 3:
        if given_2d:
            raise ConfigurationError(f"{given_2d[0]} is for 2D packings")
        camera = {name: DEFAULT_CAMERA[name] if value is None else value
                  for name, value in (("view", view), ("elevation_deg", elevation_deg),
                                      ("azimuth_deg", azimuth_deg))}
        return render3d(packing, path, color_by=DEFAULT_COLOR_BY[3] if color_by is None else color_by,
                        slice_y=slice_y, width_px=width_px, dpi=dpi,
                        shade=True if shade is None else shade, title=title,
                        max_particles=max_particles, **camera)
    if given_3d:
        raise ConfigurationError(f"{given_3d[0]} is for 3D packings")
    return render2d(packing, path, color_by=DEFAULT_COLOR_BY[2] if color_by is None else color_by,
                    highlight_surface=highlight_surface, window=window, closeups=closeups,
                    width_px=width_px, dpi=dpi, title=title, ax=ax, raster=raster)
