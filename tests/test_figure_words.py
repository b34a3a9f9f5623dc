"""Figures that say what they show (alt text), animations a screen reader follows, curves told apart without colour."""

from __future__ import annotations

import re

import numpy as np
import pytest

from twolink_edu.figure import DISTINCT, alt_text, colour_only_pairs, new_figure, seen_by_deuteranope


def _two_curves(styles=("-", "-"), colours=("tab:red", "tab:green")):
    fig = new_figure((4, 3))
    ax = fig.add_subplot()
    for k, (ls, c) in enumerate(zip(styles, colours, strict=True)):
        ax.plot([0, 1, 2], [k, k + 1, k + 3], ls=ls, color=c, label=f"curve {k}")
    ax.plot([0, 2], [0, 0], color="grey")  # unnamed: not a curve the legend tells apart
    ax.set(xlabel="episode", ylabel=r"return $\sigma_\theta$", title="two learners", xlim=(0, 2), ylim=(0, 5))
    ax.legend()
    return fig


def test_a_figures_words_name_its_title_panels_axes_ranges_curves_and_what_to_see():
    fig = _two_curves()
    fig.suptitle("Learning")
    fig.what_to_see = "curve 1 rises faster."
    words = alt_text(fig)
    assert words.startswith("Figure: Learning, 1 panel.")
    assert "'two learners'" in words and "x axis 'episode' from 0 to 2" in words
    assert "y axis 'return sigma_ theta' from 0 to 5" in words  # TeX's marks are not read out
    assert "curves: curve 0, curve 1" in words and "What to see: curve 1 rises faster." in words
    assert "$" not in words and "\\" not in words


def test_a_diagram_is_named_by_its_words():
    fig = new_figure((3, 2))
    ax = fig.add_subplot()
    ax.text(0.2, 0.5, "actor")
    ax.text(0.7, 0.5, "critic")
    ax.set_axis_off()
    assert "a diagram labelled actor; critic" in alt_text(fig)


def test_a_notebook_shows_a_figure_as_a_png_with_its_words():
    fig = _two_curves()
    data, meta = fig._repr_mimebundle_()
    assert data["image/png"][:8] == b"\x89PNG\r\n\x1a\n"
    assert meta["image/png"]["alt"] == alt_text(fig)


def test_an_episode_animation_has_words_and_named_controls_unique_to_it():
    from twolink_edu.drawing import animate_episode

    qs = np.linspace([0.0, 0.5], [1.0, 1.5], 3)
    pages = [
        animate_episode(
            qs, np.tile([60.0, 60.0], (3, 1)), rewards=np.ones(2), title="episode 3", figsize=(2, 2)
        ).to_jshtml()
        for _ in range(2)
    ]
    for page in pages:
        alt = re.search(r'<img id="_anim_img\w+" alt="([^"]+)"', page).group(1)
        assert alt.startswith("Animation of the two-link arm over 2 steps (3 frames): episode 3.")
        assert "The return at the end is 2.0." in alt
        assert re.search(r'<input id="_anim_slider\w+" aria-label="Frame of the animation \w+"', page)
    modes = [re.findall(r'aria-label="(Repetition mode[^"]*)"', page) for page in pages]
    assert all(len(m) == 1 for m in modes) and modes[0] != modes[1]  # two animations on a page: two names


def test_a_deuteranope_confuses_red_and_green_and_not_blue_and_orange():
    from matplotlib.colors import to_rgb

    def apart(a, b):
        return float(np.linalg.norm(seen_by_deuteranope(to_rgb(a)) - seen_by_deuteranope(to_rgb(b))))

    assert apart("tab:red", "tab:green") < DISTINCT < apart("tab:blue", "tab:orange")
    assert apart("black", "white") > 90  # lightness is kept


def test_curves_told_apart_only_by_confusable_colours_are_found_and_a_line_style_fixes_it():
    assert colour_only_pairs(_two_curves()) == [("curve 0", "curve 1")]
    assert colour_only_pairs(_two_curves(styles=("-", "--"))) == []
    assert colour_only_pairs(_two_curves(colours=("tab:blue", "tab:orange"))) == []


def test_the_learning_curve_plots_tell_six_curves_apart_without_colour():
    from twolink_edu.algos.common import History
    from twolink_edu.plots import band_curves, learning_curves

    rng = np.random.default_rng(0)

    def history():
        h = History(("return", "success", "wall_time"))
        for t in range(40):
            h.append(**{"return": rng.normal(), "success": float(rng.random() < 0.5), "wall_time": float(t)})
        return h

    runs = {f"learner {k}": history() for k in range(6)}
    fig = learning_curves(runs, window=5)
    assert colour_only_pairs(fig) == [] and "What to see: how soon each curve rises" in alt_text(fig)
    assert colour_only_pairs(band_curves({n: [history(), history()] for n in runs}, window=5)) == []


@pytest.mark.slow(seconds=40)
def test_every_figure_drawn_without_training_is_readable_without_colour_and_has_words():
    from twolink_edu.book.figures import FIGURES

    for name, draw in FIGURES.items():
        fig = draw()
        assert colour_only_pairs(fig) == [], name
        words = alt_text(fig)
        assert words.startswith("Figure") and "Panel 1" in words and ".png" not in words, name
