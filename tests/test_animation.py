"""FleetResult animations: frames, files, the notebook player, colours of large fleets."""

import warnings

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image, ImageChops

import mpcc
from mpcc.viz.animation import animate_fleet, robot_colors


def test_gif_has_one_frame_per_iterate_shown(tmp_path, lloyd_result):
    res = lloyd_result()
    before = plt.get_fignums()
    anim = animate_fleet(res, path=tmp_path / "run.gif", frames=[0, 4, 8])
    assert plt.get_fignums() == before, "an animation must not open pyplot figures"
    gif = Image.open(tmp_path / "run.gif")
    assert gif.format == "GIF" and gif.n_frames == 3
    gif.seek(0)
    first = gif.convert("RGB")
    gif.seek(2)
    last = gif.convert("RGB")
    assert ImageChops.difference(first, last).getbbox() is not None, "the robots moved: frames must differ"
    assert anim.path == tmp_path / "run.gif"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


@pytest.mark.filterwarnings("ignore:Animation was deleted")
def test_default_frames_are_evenly_spaced_up_to_the_budget(lloyd_result):
    from mpcc.viz.animation import DEFAULT_FRAMES

    res = lloyd_result(K=8)
    assert list(animate_fleet(res).frames) == list(range(res.iterations + 1))   # fewer iterates than the budget
    anim = animate_fleet(res, frames=6)
    assert anim.frames[0] == 0 and anim.frames[-1] == res.iterations and len(anim.frames) == 6
    assert list(animate_fleet(res, frames=100).frames) == list(range(res.iterations + 1))
    long = lloyd_result(M=2, K=2 * DEFAULT_FRAMES, seed=0)
    assert len(animate_fleet(long).frames) == DEFAULT_FRAMES


def test_notebook_player_is_html_with_every_frame(lloyd_result):
    anim = animate_fleet(lloyd_result(), frames=[0, 8], density=mpcc.GaussianMixture([[0.7, 0.7]],
                                                                                     [0.05 * np.eye(2)], [1.0]))
    html = anim._repr_html_()
    assert "<img" in html and "<script" in html
    assert html.count("data:image/png;base64") == 2 or "frames[1]" in html


def test_result_method_is_the_same_animation_without_a_warning(tmp_path, lloyd_result):
    res = lloyd_result()
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # FleetResult.animate is public (DESIGN.md)
        anim = res.animate(tmp_path / "a.gif", frames=2)
    assert Image.open(tmp_path / "a.gif").n_frames == 2 and list(anim.frames) == [0, res.iterations]


@pytest.mark.parametrize("kwargs, match", [
    ({"path": "run.avi"}, "gif or .mp4"),
    ({"frames": [0, 99]}, "outside"),
    ({"frames": 0}, ">= 1"),
    ({"fps": 0}, "fps"),
])
def test_invalid_arguments_say_what(tmp_path, kwargs, match, lloyd_result):
    if "path" in kwargs:
        kwargs = {**kwargs, "path": tmp_path / kwargs["path"]}
    with pytest.raises(ValueError, match=match):
        animate_fleet(lloyd_result(), **kwargs)


def test_not_a_result():
    with pytest.raises(TypeError, match="FleetResult"):
        animate_fleet(np.zeros((3, 2)))


def test_colours_do_not_repeat_beyond_ten_robots():
    tab10 = matplotlib.colormaps["tab10"]
    np.testing.assert_array_equal(robot_colors(4), tab10([0, 1, 4, 5]))  # no green, no red
    for n in (9, 11, 25, 60):
        c = robot_colors(n)
        assert c.shape == (n, 4)
        assert len({tuple(np.round(row, 6)) for row in c}) == n
    with pytest.raises(ValueError):
        robot_colors(-1)


@pytest.mark.slow
def test_reproduce_animate_writes_the_gif(tmp_path):
    from mpcc.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--iterations", "2", "--backend", "ipopt",
                 "--quiet", "--animate"]) == 0
    gif = Image.open(tmp_path / "fig_anim.gif")
    assert gif.n_frames == 3  # iterates 0, 1, 2 (fewer than the frame budget)


def test_notebook_player_loads_nothing_from_outside(lloyd_result):
    """matplotlib's player links Font Awesome from a CDN; ours is self-contained."""
    html = animate_fleet(lloyd_result(), frames=[0, 8])._repr_html_()
    assert "http://" not in html and "https://" not in html and 'class="fa' not in html
    assert html.count("<button") >= 9 and "&#9654;" in html
