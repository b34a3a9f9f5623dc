"""The vectorised arm equals N scalar arms with the same seeds, number for number."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import twolink_edu  # noqa: F401
from twolink_edu.control import IKController
from twolink_edu.envs.kinematic import ReachEnv, ReachVectorEnv

N = 6


def scalar_reference(n, **kwargs):
    return SyncVectorEnv([lambda: ReachEnv(**kwargs) for _ in range(n)], autoreset_mode=AutoresetMode.SAME_STEP)


@pytest.mark.parametrize("target_mode", ["random", "fixed"])
def test_vector_env_matches_scalar_envs_through_autoresets(target_mode):
    vec = ReachVectorEnv(N, target_mode=target_mode, autoreset_mode=AutoresetMode.SAME_STEP)
    ref = scalar_reference(N, target_mode=target_mode)
    obs_v, info_v = vec.reset(seed=3)
    obs_r, info_r = ref.reset(seed=3)
    assert np.array_equal(obs_v, obs_r)
    policy = IKController()  # reaches and holds, so episodes end by success and autoreset
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(400):
        a = np.clip(policy(obs_v) + rng.normal(0, 0.3, size=(N, 2)), -1, 1).astype(np.float32)
        out_v, out_r = vec.step(a), ref.step(a)
        for x, y in zip(out_v[:4], out_r[:4], strict=True):
            assert np.array_equal(x, y)
        info_v, info_r = out_v[4], out_r[4]
        for key in ("distance", "inside", "hold", "is_success", "q", "target"):
            assert np.array_equal(info_v[key], info_r[key]), key
        if "final_obs" in info_r:
            ends += int(info_r["_final_obs"].sum())
            done = info_r["_final_obs"]
            assert np.array_equal(info_v["_final_obs"], done)
            assert np.array_equal(info_v["final_obs"][done], np.stack(info_r["final_obs"][done]))
            assert np.array_equal(info_v["final_info"]["is_success"][done], info_r["final_info"]["is_success"][done])
        obs_v = out_v[0]
    assert ends >= N  # every arm went through at least one autoreset


def test_vector_env_via_gym_make_vec_and_spaces():
    vec = gym.make_vec("twolink_edu/Reach-v0", num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (4, 7) and obs in vec.observation_space
    assert vec.action_space.shape == (4, 2)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP  # Gymnasium's default


def test_gymnasiums_vector_wrappers_work_on_the_native_vector_env():
    """Gymnasium's vector wrappers expect its default autoreset (they raise on another): ours is that default."""
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    vec = RecordEpisodeStatistics(
        NormalizeObservation(gym.make_vec("twolink_edu/Reach-v0", num_envs=3, vectorization_mode="vector_entry_point"))
    )
    obs, _ = vec.reset(seed=0)
    ended = 0
    for _ in range(310):  # past the 300-step limit: every arm ends an episode and restarts
        obs, _, terminated, truncated, info = vec.step(np.ones((3, 2), dtype=np.float32))
        ended += int(np.sum(terminated | truncated))
        if "episode" in info:
            assert np.all(info["episode"]["l"][info["_episode"]] == 300)
    assert ended == 3 and obs.shape == (3, 7) and np.all(np.isfinite(obs))


def test_reset_mask_resets_only_the_masked_arms():
    vec = ReachVectorEnv(3)
    obs, _ = vec.reset(seed=0)
    vec.step(np.ones((3, 2)))
    moved, _, _, _, _ = vec.step(np.ones((3, 2)))
    obs2, _ = vec.reset(options={"reset_mask": np.array([True, False, False])})
    assert np.array_equal(obs2[1:], moved[1:])
    assert not np.array_equal(obs2[0], moved[0])


def test_vector_env_bad_input():
    vec = ReachVectorEnv(3)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((3, 2)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="for each arm"):
        vec.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        vec.step(np.full((3, 2), np.nan))
    with pytest.raises(ValueError, match="one seed per arm"):
        vec.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": [1, 0, 1]})
    with pytest.raises(ValueError, match="num_envs"):
        ReachVectorEnv(0)


def test_next_step_autoreset_matches_sync_vector_env():
    vec = ReachVectorEnv(N, autoreset_mode=AutoresetMode.NEXT_STEP)
    ref = SyncVectorEnv([lambda: ReachEnv() for _ in range(N)], autoreset_mode=AutoresetMode.NEXT_STEP)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs_v, _ = vec.reset(seed=1)
    obs_r, _ = ref.reset(seed=1)
    policy, rng, ends = IKController(), np.random.default_rng(0), 0
    for _ in range(700):
        a = np.clip(policy(obs_v) + rng.normal(0, 0.3, size=(N, 2)), -1, 1).astype(np.float32)
        out_v, out_r = vec.step(a), ref.step(a)
        for x, y in zip(out_v[:4], out_r[:4], strict=True):
            assert np.array_equal(x, y)
        obs_v = out_v[0]
        ends += int(out_r[2].sum() + out_r[3].sum())
    assert ends >= N  # episodes ended, and the next step reset them as SyncVectorEnv does


def test_make_vec_takes_render_mode_and_the_registered_limit():
    vec = gym.make_vec(
        "twolink_edu/Reach-v0", num_envs=3, vectorization_mode="vector_entry_point", render_mode="rgb_array"
    )
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 3 and frames[0].shape == (400, 400, 3)
    assert vec.unwrapped.task.max_episode_steps == 300
    short = gym.make_vec(
        "twolink_edu/Reach-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=7
    )
    short.reset(seed=0)
    for _ in range(7):
        *_, truncated, _ = short.step(np.zeros((2, 2), dtype=np.float32))
    assert truncated.all()
    with pytest.raises(ValueError, match="autoreset_mode"):
        ReachVectorEnv(2, autoreset_mode="sometimes")


def test_the_physical_arm_says_it_has_no_native_vector_form():
    with pytest.raises(ValueError, match="no native vector form.*sync"):
        gym.make_vec("twolink_edu/ReachPhysics-v0", num_envs=2, vectorization_mode="vector_entry_point")
    vec = gym.make_vec("twolink_edu/ReachPhysics-v0", num_envs=2, vectorization_mode="sync")
    assert vec.reset(seed=0)[0].shape == (2, 7)
