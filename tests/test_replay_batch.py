"""The replay buffer and the lockstep environments of a stack, tested on their own (chapters 05 and 08)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from twolink_edu.algos.batch import EnvBatch
from twolink_edu.replay import ReplayBuffer

REACH, PHYSICS = "twolink_edu/Reach-v0", "twolink_edu/ReachPhysics-v0"


def _fill(buffer: ReplayBuffer, n: int, agents: int | None = None) -> None:
    for t in range(n):
        value = t + 100.0 * np.arange(agents) if agents else np.asarray(float(t))  # agent k's transitions: 100 k + t
        column = value[..., None]
        buffer.add(column + np.zeros(3), -column + np.zeros(2), value, column + 1 + np.zeros(3), value % 2)


def test_the_ring_overwrites_the_oldest_and_samples_only_what_it_holds():
    buffer = ReplayBuffer(4, 3, 2)
    _fill(buffer, 6)  # transitions 0..5 into 4 slots: 2, 3, 4, 5 remain, 4 and 5 where 0 and 1 were
    assert len(buffer) == 4 and buffer.ptr == 2
    np.testing.assert_array_equal(buffer.rew, [4, 5, 2, 3])
    batch = buffer.sample(500, np.random.default_rng(0))
    assert set(batch["rew"].tolist()) == {2, 3, 4, 5}  # uniform over what is held, never a stale zero
    np.testing.assert_array_equal(batch["next_obs"][:, 0], batch["rew"] + 1)  # the fields of one transition agree
    np.testing.assert_array_equal(batch["act"][:, 0], -batch["rew"])
    counts = np.bincount(batch["rew"].astype(int))[2:]
    assert counts.min() > 80  # about 125 each: uniform
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, 3, 2).sample(1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 3, 2)


def test_a_stack_of_buffers_samples_each_agent_as_its_own_buffer_would():
    stack, alone = ReplayBuffer(5, 3, 2, agents=2), ReplayBuffer(5, 3, 2)
    _fill(stack, 7, agents=2)
    _fill(alone, 7)
    rngs = [np.random.default_rng(1), np.random.default_rng(2)]
    got = stack.sample(8, rngs)
    assert got["obs"].shape == (2, 8, 3)
    np.testing.assert_array_equal(got["rew"][0], alone.sample(8, np.random.default_rng(1))["rew"])
    np.testing.assert_array_equal(got["rew"][1] - 100, alone.sample(8, np.random.default_rng(2))["rew"])
    one = stack.select(1)
    assert one.agents is None and len(one) == 5
    one.rew[:] = -1  # a copy: the stack keeps its own
    assert np.all(stack.rew[1] >= 100)
    with pytest.raises(ValueError, match="from a stack"):
        alone.select(0)


def test_a_buffer_restored_from_its_state_samples_as_it_did():
    buffer = ReplayBuffer(6, 3, 2)
    _fill(buffer, 9)
    again = ReplayBuffer(6, 3, 2)
    again.load(buffer.state())
    assert (again.ptr, again.size) == (buffer.ptr, buffer.size)
    for name, value in buffer.sample(10, np.random.default_rng(3)).items():
        np.testing.assert_array_equal(again.sample(10, np.random.default_rng(3))[name], value)
    with pytest.raises(ValueError, match="shape"):
        ReplayBuffer(5, 3, 2).load(buffer.state())


@pytest.mark.parametrize("env", [REACH, PHYSICS])
def test_k_environments_in_lockstep_give_what_k_single_envs_give(env):
    seeds = [3, 7]
    batch = EnvBatch(env, 2)
    singles = [gym.make(env) for _ in seeds]
    np.testing.assert_allclose(
        batch.reset(seeds), np.stack([e.reset(seed=s)[0] for e, s in zip(singles, seeds, strict=True)])
    )
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        step = batch.step(a)
        for k, e in enumerate(singles):
            obs, r, terminated, truncated, info = e.step(a[k])
            np.testing.assert_allclose(step.next_obs[k], obs, rtol=1e-6, atol=1e-6)
            assert step.reward[k] == pytest.approx(r) and step.terminated[k] == terminated
            assert step.success[k] == info["is_success"]


def test_an_ended_episode_waits_for_restart_and_a_kept_env_keeps_its_generator():
    """Nothing restarts by itself (a checkpoint may fall between an episode's end and the next draw); ``keep`` drops
    the environments of agents that left, the others go on as they would have."""
    batch = EnvBatch(REACH, 2)
    batch.reset([0, 1])
    states = [dict(r.bit_generator.state) for r in batch.rngs]
    still = np.zeros((2, 2), dtype=np.float32)  # the arm never moves: both episodes run to the 300-step limit
    for _ in range(300):
        step = batch.step(still)
    assert step.truncated.all() and [r.bit_generator.state for r in batch.rngs] == states  # ended, nothing drawn
    batch.keep(np.array([1]))
    assert batch.live.tolist() == [1] and batch.rngs[0].bit_generator.state == states[1]
    obs = step.obs[1:].copy()
    batch.restart(np.array([True]), obs)
    assert batch.rngs[0].bit_generator.state != states[1] and np.any(obs != step.obs[1:])  # the next episode drawn


def test_several_agents_need_an_id_or_a_factory():
    with pytest.raises(ValueError, match="one env each"):
        EnvBatch(gym.make(REACH), 2)
    assert EnvBatch(lambda: gym.make("Pendulum-v1"), 2).episode_limit == 200
