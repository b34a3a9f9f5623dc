"""Every figure the book shows names its axes: the package's figures (drawn here and checked) and the chapters' own
(each cell that makes axes labels them, or draws with a helper that does, itself checked here)."""

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from matplotlib.figure import Figure

from twolink_edu.book import catalogue

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow(seconds=25)  # the package's figures, drawn
LABELLING_HELPERS = ("draw_scene", "draw_space", "draw_sigma_paths")
"""The package's drawing functions chapters call on their own axes; each labels both axes (checked below)."""


def unlabelled(fig: Figure) -> list[str]:
    """The axes of ``fig`` that show data but lack an x or y label (a 3-D one also z), by title."""
    found = []
    for ax in fig.get_axes():
        if not ax.axison or not (ax.lines or ax.collections or ax.patches or ax.images or ax.containers):
            continue  # a colour bar's or a diagram's axes, or an empty one
        names = ("x", "y", "z") if ax.name == "3d" else ("x", "y")
        missing = [k for k in names if not getattr(ax, f"get_{k}label")()]
        if missing:
            found.append(f"{ax.get_title()[:50]!r} lacks its {', '.join(missing)} label")
    return found


def test_the_check_finds_an_unlabelled_axes():
    fig = Figure()
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("x")
    assert unlabelled(fig) == ["'' lacks its y label"]


def _tiny_runs(name: str, folder: Path, monkeypatch) -> Path:
    """Runs of a figure that does not ship its own: each curve's learner for 2 short episodes, on its env."""
    from twolink_edu import experiments
    from twolink_edu.algos import a3c, ddpg, ppo

    small = {ddpg: ddpg.Config(hidden_sizes=(8,), learning_starts=20, max_episode_steps=30),
             ppo: ppo.Config(hidden_sizes=(8,), workers=1, max_episode_steps=30),
             a3c: a3c.Config(hidden_sizes=(8,), workers=1, max_episode_steps=30)}  # fmt: skip
    curves = {
        c: experiments.Curve(s.learner, small[s.learner], env=s.env) for c, s in experiments.EXPERIMENTS[name].items()
    }
    monkeypatch.setitem(experiments.EXPERIMENTS, name, curves)
    for curve in curves:
        experiments.run_seeds(name, curve, [0], 2, out_dir=folder, eval_episodes=1)
    return folder


@pytest.mark.parametrize("name", [*catalogue.DRAWN, *catalogue.FROM_RUNS])
def test_every_figure_of_the_package_labels_its_axes(name, tmp_path, monkeypatch):
    from twolink_edu import experiments
    from twolink_edu.runs import RESULTS_DIR

    draw = catalogue.drawing({**catalogue.DRAWN, **catalogue.FROM_RUNS}[name])
    shipped = name in catalogue.DRAWN or any(RESULTS_DIR.glob(f"{name}_*.json"))
    drawn = draw() if shipped else draw(results_dir=_tiny_runs(name, tmp_path, monkeypatch))
    assert name in catalogue.DRAWN or name in experiments.EXPERIMENTS
    for fig in drawn if isinstance(drawn, (list, tuple)) else [drawn]:
        assert not unlabelled(fig), f"{name}: {unlabelled(fig)}"


def test_the_drawing_helpers_the_chapters_use_label_their_axes():
    import twolink_edu  # noqa: F401  (registers the environments)
    from twolink_edu import experiments
    from twolink_edu.book.fig_noise import draw_sigma_paths
    from twolink_edu.drawing import draw_scene, draw_space
    from twolink_edu.envs import REACH_PHYSICS_ID

    env = gym.make(REACH_PHYSICS_ID).unwrapped
    env.reset(seed=0)
    for draw in (
        lambda ax: draw_scene(ax, np.zeros(2), np.array([50.0, 50.0])),
        lambda ax: draw_space(ax, env.space, env.target, env.task),
        lambda ax: draw_sigma_paths(ax, experiments.stored_runs("fig7")["parameter noise"][:1], 50),
    ):
        fig = Figure()
        draw(fig.add_subplot())
        assert not unlabelled(fig)


MAKES_AXES = re.compile(r"add_subplot\(|\.subplots\(")


@pytest.mark.parametrize("path", sorted((ROOT / "book").glob("*.ipynb")), ids=lambda p: p.stem)
def test_every_chapter_cell_that_makes_axes_labels_them(path):
    for i, cell in enumerate(json.loads(path.read_text())["cells"]):
        src = "".join(cell["source"])
        if cell["cell_type"] != "code" or not MAKES_AXES.search(src):
            continue
        labels = ("xlabel" in src and "ylabel" in src) or 'axis("off")' in src
        assert labels or any(f"{h}(" in src for h in LABELLING_HELPERS), (
            f"{path.name} cell {i} makes axes without naming both (set_xlabel/set_ylabel, or a labelling helper)"
        )
