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
from twolink_edu.files import MARKER
from twolink_edu.runs import RESULTS_DIR, load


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


def test_an_animation_of_the_spatial_arm_draws_it_in_three_dimensions():
    from twolink_edu.envs.kinematic import ReachEnv as Env
    from twolink_edu.task import ReachTask

    env = Env(task=ReachTask(dims=3))
    episode = rollout(env, RandomPolicy(env.action_space, seed=0), seed=0)
    anim = animate_episode(episode.q[:4], episode.target[:4], env.task, rewards=episode.rewards[:3])
    anim._func(3)
    ax = anim._fig.axes[0]
    assert ax.name == "3d" and len(ax.lines) > 12  # the links, their shadow and the cube's 12 edges
    assert f"return {episode.rewards[:3].sum():.1f}" in ax.get_title()
    with pytest.raises(ValueError, match=r"\(T, 3\)"):
        animate_episode(episode.q[:4, :2], episode.target[:4, :2], env.task)


def test_explorer_builds_on_the_same_drawing():
    widget = explorer()
    names = {c.description for c in widget.children if hasattr(c, "description")}
    assert {"q1 (rad)", "q2 (rad)", "target x", "target y"} <= names


def _explorers():
    """Each explorer of the book, built as its chapter builds it (small inputs where the chapter's are large)."""
    from twolink_edu.book import explorers

    def trained_actor():
        actor = load(RESULTS_DIR / "fig7_parameter-noise_seed0.json").agent().actor.net
        states = np.array([ReachEnv().reset(seed=i)[0] for i in range(32)])
        return explorers.param_noise_explorer(actor, states)

    return {
        "pose (01)": explorers.explorer,
        "physics (03)": explorers.physics_explorer,
        "gamma (05)": lambda: explorers.discount_explorer(np.r_[np.full(10, -0.2), np.ones(50)], 0.9),
        "tau (05)": explorers.soft_update_explorer,
        "epsilon (07)": explorers.clip_explorer,
        "window (08)": explorers.window_explorer,
        "sigma and delta (09)": trained_actor,
        "inverse kinematics in 3-D (11)": explorers.ik_explorer_3d,
    }


@pytest.mark.parametrize("name", list(_explorers()))
def test_an_explorer_shows_its_first_frame_at_once_and_redraws_when_a_slider_moves(name):
    """The picture is in the widget's own state from the start (no blank output area until a slider moves)."""
    import ipywidgets as widgets

    widget = _explorers()[name]()
    image = next(c for c in widget.children if isinstance(c, widgets.Image))
    first = image.value
    assert first[:8] == b"\x89PNG\r\n\x1a\n" and len(first) > 5000
    sliders = [c for c in widget.children if isinstance(c, (widgets.FloatSlider, widgets.IntSlider))]
    assert sliders and all(s.style.description_width == "120px" for s in sliders)  # labels are not cut
    slider = sliders[0]
    slider.value = slider.max if slider.value != slider.max else slider.min
    assert image.value != first


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_figure_draws_and_saves_atomically(name, tmp_path):
    paths = save_figure(FIGURES[name](), name, tmp_path)
    assert [p.name for p in paths] == [f"{name}.png", f"{name}.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert all(p.stat().st_mode & 0o777 == 0o644 for p in paths)  # readable by others, like any file a user saves
    # no temp files left; the folder's marker records each figure's SHA-256 (a later call replaces only those)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([MARKER, *(p.name for p in paths)])


def test_the_ik_controller_with_the_nominal_model_misses_on_an_arm_with_other_links():
    """What "applicability" is about: the IK controller aims at the nominal model's angles; a policy has no model."""
    from twolink_edu.book.fig_applicability import applicability_figure, model_error_sweep

    sweep = model_error_sweep(errors=(0, 10), seeds=1, episodes=3)
    assert [r.success_rate for r in sweep.ik] == [1.0, 0.0]  # links 110 and 90: it converges beside the target
    assert len(sweep.ddpg_nominal) == 2 and len(sweep.ddpg_nominal[0]) == 1
    fig = applicability_figure(sweep, {10.0: [0.9, 1.0]})
    assert fig.axes[0].get_xlabel().startswith("link error")
