"""btr.pictures.render picks the 2D or the 3D renderer from the packing."""
import numpy as np
import pytest

import btr
from btr.packing import Packing
from btr.pictures import render, render2d, render3d


@pytest.fixture(scope="module")
def spheres():
    centres = [[1, 1, 1], [3, 1, 1], [1, 3, 1], [2, 2, 2.5]]
    return Packing(centres, np.ones(4), np.full((4, 3), -2),
                   {"container": btr.Box(4.0, 4.0).to_dict()})


@pytest.fixture(scope="module")
def disks():
    return Packing([[1.0, 1.0], [3.0, 1.0], [2.0, 2.7]], np.ones(3), np.full((3, 2), -2),
                   {"container": btr.Box(4.0).to_dict()})


def labels(figure):
    return sorted(ax.get_label() for ax in figure.axes)


def test_3d_packings_go_to_the_3d_renderer_with_its_options(spheres, tmp_path):
    figure = render(spheres, tmp_path / "s.png", width_px=300, slice_y=1.0,
                    view="orthographic", elevation_deg=40.0, azimuth_deg=10.0)
    assert labels(figure) == ["3d view", "colorbar", "slice"]   # colours: heights
    assert (tmp_path / "s.png").stat().st_size > 0
    title = next(ax for ax in figure.axes if ax.get_label() == "3d view").get_title()
    assert title.startswith("orthographic, elevation 40") and "azimuth 10" in title
    default = next(ax for ax in render(spheres, width_px=300).axes
                   if ax.get_label() == "3d view").get_title()
    assert default.startswith("perspective, elevation 25") and "azimuth -60" in default
    assert labels(render(spheres, width_px=300, color_by="none")) == ["3d view"]


def test_2d_packings_go_to_the_2d_renderer(disks):
    figure = render(disks, width_px=300, highlight_surface=True, window=(0, 4, 0, 4))
    assert "3d view" not in labels(figure)
    assert len(figure.axes) == len(render2d(disks, width_px=300, window=(0, 4, 0, 4)).axes)


@pytest.mark.parametrize("options, message", [
    ({"view": "perspective"}, "view is for 3D packings"),
    ({"slice_y": 1.0}, "slice_y is for 3D packings"),
    ({"shade": False}, "shade is for 3D packings"),
    ({"max_particles": 10}, "max_particles is for 3D packings"),
])
def test_3d_options_on_a_2d_packing_are_refused(disks, options, message):
    with pytest.raises(btr.ConfigurationError, match=message):
        render(disks, **options)


@pytest.mark.parametrize("options, message", [
    ({"highlight_surface": True}, "highlight_surface is for 2D packings"),
    ({"window": (0, 1, 0, 1)}, "window is for 2D packings"),
    ({"closeups": [(0, 1, 0, 1)]}, "closeups is for 2D packings"),
])
def test_2d_options_on_a_3d_packing_are_refused(spheres, options, message, tmp_path):
    with pytest.raises(btr.ConfigurationError, match=message):
        render(spheres, tmp_path / "no.png", **options)
    assert not (tmp_path / "no.png").exists()


@pytest.mark.parametrize("color_by", ["", "purple"])
def test_unknown_colours_are_not_replaced_by_the_default(spheres, disks, color_by):
    for packing in (spheres, disks):
        with pytest.raises(btr.ConfigurationError, match="color_by"):
            render(packing, color_by=color_by)


def test_the_renderers_stay_available_and_keep_their_dimension(spheres, disks):
    with pytest.raises(btr.ConfigurationError, match="render3d draws 3D packings"):
        render3d(disks)
    with pytest.raises(btr.ConfigurationError, match="render2d draws 2D packings"):
        render2d(spheres)
