"""The interactive explorers of chapters 01 and 03 (ipywidgets): move a value, watch the arm and its numbers."""

from __future__ import annotations

import numpy as np

from twolink_edu.drawing import draw_scene, draw_space
from twolink_edu.kinematics import forward_kinematics
from twolink_edu.task import ReachTask


def explorer(task: ReachTask | None = None):
    """An ipywidgets explorer: joint-angle and target sliders, the scene, the state and reward.

    Built on :func:`draw_scene` and the task's own rules, so what it shows is what the
    environment computes.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    task = task or ReachTask()

    def show(q1: float, q2: float, gx: float, gy: float) -> None:
        q, g = np.array([q1, q2]), np.array([gx, gy])
        p_elbow, p_tip = forward_kinematics(q, task.l1, task.l2)
        inside = task.is_inside(p_tip, g)
        obs = task.observe(p_elbow, p_tip, g, inside)
        d = float(np.hypot(*(p_tip - g)))
        r = task.reward(d, inside, False)
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        draw_scene(ax, q, g, task, title=f"d = {d:.1f}   r (one step, hold not done) = {r:.3f}")
        plt.show()
        print("state:", np.array2string(obs, precision=3))

    angle = dict(min=-np.pi, max=np.pi, step=0.01, continuous_update=True)
    coord = dict(min=-task.target_range, max=task.target_range, step=1.0)
    return widgets.interactive(
        show,
        q1=widgets.FloatSlider(value=0.5, description="q1 (rad)", **angle),
        q2=widgets.FloatSlider(value=1.0, description="q2 (rad)", **angle),
        gx=widgets.FloatSlider(value=100.0, description="target x", **coord),
        gy=widgets.FloatSlider(value=100.0, description="target y", **coord),
    )


def physics_explorer():
    """An ipywidgets explorer for the physical arm: gravity, torque limit and start angles.

    Each change runs one episode of the IK controller on ``ReachPhysics-v0`` with a fixed
    target and draws the tip's path beside the final pose, drawn from the pymunk space.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    from twolink_edu.control import IKController, decode_state
    from twolink_edu.envs.physics import ReachPhysicsEnv
    from twolink_edu.evaluation import rollout

    def show(gravity: float, log10_torque: float, q1: float, q2: float) -> None:
        env = ReachPhysicsEnv(gravity=gravity, max_torque=10.0**log10_torque)
        episode = rollout(env, IKController(env.task), options={"q": (q1, q2), "target": (60.0, 60.0)})
        tips = np.array([decode_state(o, env.task)[1] for o in episode.obs])
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        outcome = "success" if episode.success else "no success"
        draw_space(
            ax, env.space, env.target, env.task, title=f"{episode.length} steps, {outcome}, return {episode.ret:.1f}"
        )
        ax.plot(*tips.T, color="crimson", lw=0.8)
        plt.show()

    angle = dict(min=-np.pi, max=np.pi, step=0.05)
    return widgets.interactive(
        show,
        gravity=widgets.FloatSlider(value=981.0, min=0.0, max=2000.0, step=10.0, description="gravity"),
        log10_torque=widgets.FloatSlider(value=5.5, min=4.0, max=7.0, step=0.05, description="log10 torque"),
        q1=widgets.FloatSlider(value=-1.5, description="start q1", **angle),
        q2=widgets.FloatSlider(value=0.5, description="start q2", **angle),
    )
