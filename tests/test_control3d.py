"""Traditional control in 3-D (chapter 11): both controllers read the spatial arm's state and reach every target,
on the kinematic arm and on the MuJoCo arm."""

import gymnasium as gym
import numpy as np
import pytest

import twolink_edu  # noqa: F401  (registers the environments)
from twolink_edu.control import IKController, TaskSpaceController, decode_state, measured_angles
from twolink_edu.envs import REACH_3D_ID, REACH_3D_PHYSICS_ID
from twolink_edu.task import ReachTask

SPATIAL = ReachTask(dims=3)


def test_the_state_decodes_to_the_arms_positions_and_angles():
    env = gym.make(REACH_3D_ID)
    obs, info = env.reset(seed=3)
    p_elbow, p_tip, g = decode_state(obs, SPATIAL)
    np.testing.assert_allclose(g, info["target"], atol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(p_tip - g), info["distance"], atol=1e-3)
    np.testing.assert_allclose(measured_angles(obs, SPATIAL), info["q"], atol=1e-5)
    with pytest.raises(ValueError, match="12 values"):
        decode_state(obs[:10], SPATIAL)


@pytest.mark.parametrize("env_id", [REACH_3D_ID, REACH_3D_PHYSICS_ID])
@pytest.mark.parametrize("controller", [IKController, TaskSpaceController])
def test_both_controllers_reach_and_hold_every_target_in_space(env_id, controller):
    policy, env = controller(SPATIAL), gym.make(env_id)
    lengths = []
    for episode in range(20):
        obs, _ = env.reset(seed=1000 + episode)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy(obs).astype(np.float32))
        assert info["is_success"], f"episode {episode}"
        lengths.append(info["hold"])
    assert all(h == 50 for h in lengths)
