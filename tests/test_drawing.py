"""Drawing: the pure drawing functions, the animation, the explorer, and the figures."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twolink_edu.book.explorers import explorer
from twolink_edu.book.figures import FIGURES, save_figure
from twolink_edu.drawing import animate_episode, draw_scene
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.evaluation import RandomPolicy, rollout


def test_draw_scene_draws_on_the_given_axes():
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_scene(ax, (0.5, 1.0), (100.0, 100.0))
    assert ax.patches or ax.lines
    assert ax.get_aspect() == 1.0


def test_episode_animation_to_jshtml():
    env = ReachEnv()
    episode = rollout(env, RandomPolicy(env.action_space, seed=0), seed=0)
    anim = animate_episode(episode.q[:6], episode.target[:6], env.task, rewards=episode.rewards[:5])
    html = anim.to_jshtml()
    assert "<img" in html or "img id" in html
    with pytest.raises(ValueError, match="shape"):
        animate_episode(np.zeros((5, 2)), np.zeros((4, 2)))


def test_an_animation_of_every_kth_step_keeps_the_last_frame_and_the_true_return():
    env = ReachEnv()
    episode = rollout(env, RandomPolicy(env.action_space, seed=0), seed=0)
    q, g, r = episode.q[:8], episode.target[:8], episode.rewards[:7]
    anim = animate_episode(q, g, env.task, rewards=r, every=3, title="seven steps")
    frames = list(anim.new_frame_seq())
    assert frames == [0, 3, 6, 7]  # every third step, and the end
    anim._func(7)  # draw the last frame: its title carries the return of all seven steps, not of every third
    assert f"return {r.sum():.1f}" in anim._fig.axes[0].get_title()
    assert anim._fig.get_suptitle() == "seven steps"
    with pytest.raises(ValueError, match="every"):
        animate_episode(q, g, every=0)


def test_explorer_builds_on_the_same_drawing():
    widget = explorer()
    names = {c.description for c in widget.children if hasattr(c, "description")}
    assert {"q1 (rad)", "q2 (rad)", "target x", "target y"} <= names


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_figure_draws_and_saves_atomically(name, tmp_path):
    paths = save_figure(FIGURES[name](), name, tmp_path)
    assert [p.name for p in paths] == [f"{name}.png", f"{name}.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)  # no temp files left
