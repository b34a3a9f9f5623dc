"""Hindsight experience replay: a relabelling computed by hand, SB3's HerReplayBuffer's sampling statistics on the
same episodes, a broken relabelling caught, DDPG with HER under every exploration and as a stack, and learning."""

import functools

import gymnasium as gym
import numpy as np
import pytest

from twolink_edu import her
from twolink_edu.algos import ddpg
from twolink_edu.her import STRATEGIES, GoalInput, HindsightReplay
from twolink_edu.task import ReachTask

UNSET = (-1.0, -1.0)
"""The desired goal every stored transition has: a sampled one with another goal was relabelled."""


class Counter(gym.Env):
    """A goal env whose goals say where they were achieved: ``(episode, step)`` after step ``t`` is ``(e, t + 1)``;
    its reward is 0 where the achieved goal is the desired one and -1 elsewhere, which ends the episode."""

    observation_space = gym.spaces.Dict(
        {
            "observation": gym.spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "achieved_goal": gym.spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "desired_goal": gym.spaces.Box(-np.inf, np.inf, (2,), np.float64),
        }
    )
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def compute_reward(self, achieved_goal, desired_goal, info):
        return np.where(np.all(np.asarray(achieved_goal) == np.asarray(desired_goal), axis=-1), 0.0, -1.0)

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return np.all(np.asarray(achieved_goal) == np.asarray(desired_goal), axis=-1)


def _steps(lengths):
    """Each transition of episodes of these lengths: (observation, next observation) as dicts, and whether it ends."""
    for e, n in enumerate(lengths):
        for t in range(n):
            obs = {"observation": [e, t], "achieved_goal": [e, t], "desired_goal": UNSET}
            nxt = {"observation": [e, t + 1], "achieved_goal": [e, t + 1], "desired_goal": UNSET}
            yield ({k: np.array(v, dtype=float) for k, v in d.items()} for d in (obs, nxt)), t == n - 1


def ours(lengths, strategy, k, capacity=1000) -> HindsightReplay:
    goals = GoalInput.of(Counter())
    replay = HindsightReplay(capacity, goals, strategy, k, dtype=np.float64)
    for (obs, nxt), ended in _steps(lengths):
        replay.add(goals.flat(obs), [0.0], -1.0, goals.flat(nxt), 0.0, {"achieved_goal": nxt["achieved_goal"]}, ended)
    return replay


def sampled(replay: HindsightReplay, batches: int, rng) -> dict[str, np.ndarray]:
    """Many minibatches as columns: episode, step t, the goal (episode, step after), reward, terminated."""
    got = [replay.sample(256, rng) for _ in range(batches)]
    obs = np.concatenate([b["obs"] for b in got])
    return {
        "e": obs[:, 0], "t": obs[:, 1], "goal": obs[:, 2:],
        "rew": np.concatenate([b["rew"] for b in got]), "terminated": np.concatenate([b["terminated"] for b in got]),
    }  # fmt: skip


def test_a_tiny_episodes_relabelled_goals_and_rewards_are_the_ones_computed_by_hand():
    """Episode 0 reaches goals 1, 2, 3 (its steps t = 0, 1, 2); episode 1 reaches 1, 2.  Every relabelled goal and
    reward drawn is in the table below (reward 0 and the end only where the goal is the one this step reached), and
    every entry of the table is drawn."""
    future = {  # (episode, t, relabelled goal's step) -> reward
        (0, 0, 1): 0.0, (0, 0, 2): -1.0, (0, 0, 3): -1.0, (0, 1, 2): 0.0, (0, 1, 3): -1.0, (0, 2, 3): 0.0,
        (1, 0, 1): 0.0, (1, 0, 2): -1.0, (1, 1, 2): 0.0,
    }  # fmt: skip
    final = {(0, 0, 3): -1.0, (0, 1, 3): -1.0, (0, 2, 3): 0.0, (1, 0, 2): -1.0, (1, 1, 2): 0.0}
    episode = {(e, t, j): 0.0 if j == t + 1 else -1.0 for e, n in ((0, 3), (1, 2)) for t in range(n)
               for j in range(1, n + 1)}  # fmt: skip
    for strategy, table in (("future", future), ("final", final), ("episode", episode)):
        s = sampled(ours([3, 2], strategy, k=4), 20, np.random.default_rng(0))
        relabelled = np.any(s["goal"] != UNSET, axis=1)
        assert np.all(s["rew"][~relabelled] == -1.0) and not s["terminated"][~relabelled].any()  # as stored
        assert np.all(s["goal"][relabelled, 0] == s["e"][relabelled])  # a goal of its own episode
        drawn = {}
        for e, t, j, r, end in zip(*(s[c][relabelled] for c in ("e", "t")), s["goal"][relabelled, 1],
                                   s["rew"][relabelled], s["terminated"][relabelled], strict=True):  # fmt: skip
            drawn[int(e), int(t), int(j)] = r
            assert end == (r == 0.0)
        assert drawn == table, strategy


def test_an_episode_overwritten_in_part_is_not_drawn_and_one_under_way_neither():
    replay = ours([4, 3, 2], "future", k=4, capacity=6)  # the third episode overwrites the first's first three steps
    s = sampled(replay, 10, np.random.default_rng(1))
    assert set(s["e"].astype(int).tolist()) == {1, 2}
    goals = GoalInput.of(Counter())
    (obs, nxt), _ = next(_steps([5]))
    replay.add(goals.flat(obs), [0.0], -1.0, goals.flat(nxt), 0.0, {"achieved_goal": nxt["achieved_goal"]}, False)
    assert set(sampled(replay, 10, np.random.default_rng(1))["e"].astype(int).tolist()) == {1, 2}


def sb3(lengths, strategy, k, batches: int, seed: int) -> dict[str, np.ndarray]:
    """The same episodes in Stable-Baselines3's HerReplayBuffer, sampled as :func:`sampled` does."""
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = Counter()
    buffer = HerReplayBuffer(
        1000, env.observation_space, env.action_space, DummyVecEnv([Counter]), n_sampled_goal=k,
        goal_selection_strategy=strategy,
    )  # fmt: skip
    for (obs, nxt), ended in _steps(lengths):
        one = [{key: v[None] for key, v in d.items()} for d in (obs, nxt)]
        buffer.add(*one, np.zeros((1, 1)), np.array([-1.0]), np.array([ended]), [{}])
    np.random.seed(seed)  # noqa: NPY002 -- SB3 draws from NumPy's global generator
    got = [buffer.sample(256) for _ in range(batches)]
    obs = np.concatenate([b.observations["observation"].numpy() for b in got])
    goal = np.concatenate([b.observations["desired_goal"].numpy() for b in got])
    return {"e": obs[:, 0], "t": obs[:, 1], "goal": goal, "rew": np.concatenate([b.rewards.numpy()[:, 0] for b in got])}


LENGTHS = [3, 7, 12, 20, 30, 50]


def statistics(s: dict[str, np.ndarray], lengths=LENGTHS) -> tuple[float, np.ndarray]:
    """The share of relabelled transitions, and the distribution of the relabelled goal's step relative to the
    transition's (``j - t``, from -49 to 49), each as a fraction of the relabelled ones."""
    relabelled = np.any(s["goal"] != UNSET, axis=1)
    offsets = (s["goal"][relabelled, 1] - 1 - s["t"][relabelled]).astype(int)
    return relabelled.mean(), np.bincount(offsets + max(lengths), minlength=2 * max(lengths)) / relabelled.sum()


@pytest.mark.parametrize(("strategy", "k"), [("future", 4), ("future", 1), ("final", 4), ("episode", 2)])
def test_relabelling_draws_as_sb3s_her_replay_does_on_the_same_episodes(strategy, k):
    """The share of relabelled transitions is k/(k+1), and the goals' steps relative to the transition have SB3's
    distribution (total variation distance; 40 000 draws each: its noise is about 0.02)."""
    share, offsets = statistics(sampled(ours(LENGTHS, strategy, k), 160, np.random.default_rng(0)))
    share_sb3, offsets_sb3 = statistics(sb3(LENGTHS, strategy, k, 160, seed=0))
    assert abs(share - k / (k + 1)) < 0.01 and abs(share_sb3 - k / (k + 1)) < 0.01
    assert 0.5 * np.abs(offsets - offsets_sb3).sum() < 0.06
    assert strategy != "future" or offsets[: max(LENGTHS)].sum() == 0  # future: never a goal from the past


def test_a_relabelling_with_goals_from_the_past_is_caught(monkeypatch):
    """Goals drawn up to step t instead of from t on: the comparison with SB3 above fails."""

    def from_the_past(t, T, strategy, k, rng):
        return rng.random(t.shape) < k / (k + 1), rng.integers(0, t + 1)

    monkeypatch.setattr(her, "hindsight_goals", from_the_past)
    share, offsets = statistics(sampled(ours(LENGTHS, "future", 4), 160, np.random.default_rng(0)))
    _, offsets_sb3 = statistics(sb3(LENGTHS, "future", 4, 160, seed=0))
    assert abs(share - 0.8) < 0.01  # the share alone does not tell
    assert 0.5 * np.abs(offsets - offsets_sb3).sum() > 0.5 and offsets[: max(LENGTHS)].sum() > 0.5


SPARSE = "twolink_edu/ReachGoalSparse-v0"
SMALL = dict(batch_size=8, hidden_sizes=(16,), learning_starts=40, max_episode_steps=20, dtype="float64")


@pytest.mark.parametrize("noise", ["gaussian", "ou", "param", "none"])
def test_ddpg_with_her_trains_under_every_exploration_and_a_stack_is_its_seeds_alone(noise):
    for strategy in STRATEGIES:
        cfg = ddpg.Config(**SMALL, noise=noise, her=strategy, her_k=2, param_adapt_every=10)
        stack = ddpg.train_seeds(SPARSE, cfg, seeds=[3, 0], episodes=4)
        for agent, seed in zip(stack, [3, 0], strict=True):
            assert isinstance(agent.replay, HindsightReplay) and agent.learn_steps > 0
            if strategy == "future":
                alone = ddpg.train(SPARSE, cfg, seed=seed, episodes=4)
                for key in ("return", "length", "sigma", "critic_loss", "actor_loss"):
                    np.testing.assert_allclose(agent.history[key], alone.history[key], rtol=1e-9, err_msg=key)
                np.testing.assert_allclose(agent.critic.theta, alone.critic.theta, rtol=1e-9, atol=1e-12)


def test_her_is_off_by_default_and_its_settings_are_checked():
    assert ddpg.Config().her is None and ddpg.Config().her_k == 4
    agent = ddpg.train(SPARSE, ddpg.Config(**SMALL), episodes=3)  # a goal env without HER: its replay as stored
    assert type(agent.replay).__name__ == "ReplayBuffer" and agent.obs_dim == 4 + 2
    with pytest.raises(ValueError, match="Config.her must be None or one of future, final, episode"):
        ddpg.Config(her="past")
    with pytest.raises(ValueError, match="her_k must be a whole number >= 1"):
        ddpg.Config(her="future", her_k=0)
    with pytest.raises(ValueError, match="learning_starts .* must be >= max_episode_steps"):
        ddpg.Config(her="future", learning_starts=10, max_episode_steps=20)
    with pytest.raises(ValueError, match="replay_size .* must be >= max_episode_steps"):
        ddpg.Config(her="future", batch_size=8, replay_size=10, learning_starts=20, max_episode_steps=20)
    with pytest.raises(ValueError, match="train on a goal env"):
        ddpg.train("twolink_edu/Reach-v0", ddpg.Config(**{**SMALL, "her": "future"}), episodes=1)
    assert ddpg.Config.from_dict(ddpg.Config(her="final").as_dict()).her == "final"


def test_a_run_with_her_resumed_from_its_checkpoint_gives_the_uninterrupted_numbers(tmp_path):
    cfg = ddpg.Config(**SMALL, her="future", checkpoint_every=2)
    whole = ddpg.train(SPARSE, cfg, seed=1, episodes=6)
    ddpg.train(SPARSE, cfg, seed=1, episodes=4, checkpoint=tmp_path / "run.npz")
    resumed = ddpg.train(SPARSE, cfg, seed=1, episodes=6, checkpoint=tmp_path / "run.npz")
    np.testing.assert_allclose(resumed.history["return"], whole.history["return"], rtol=1e-9)
    np.testing.assert_allclose(resumed.critic.theta, whole.critic.theta, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="hindsight replay lives in checkpoints"):
        whole.save(tmp_path / "agent.npz", replay=True)
    assert ddpg.DDPG.load(whole.save(tmp_path / "agent.npz")).act(np.zeros(6)).shape == (2,)


def greedy_success(agent, env_fn, episodes: int = 50, seed: int = 10_000) -> float:
    """The share of ``episodes`` (seeds ``seed``, ``seed + 1``, ...) the agent's deterministic policy succeeds in."""
    env = env_fn()
    goals, wins = GoalInput.of(env), 0
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(agent.act(goals.flat(obs)))
            done = terminated or truncated
        wins += info["is_success"]
    return wins / episodes


REACH_ONCE = functools.partial(gym.make, SPARSE, task=ReachTask(hold_steps=1), max_episode_steps=40)
"""The sparse planar goal env, success as soon as the tip is inside (a hold of one step), 40 steps an episode."""
LEARN = dict(hidden_sizes=(64, 64), batch_size=128, learning_starts=160, max_episode_steps=40, lr_actor=1e-3,
             lr_critic=1e-3, tau=0.05, gamma=0.95, sigma_start=0.2, sigma_end=0.2)  # fmt: skip


@pytest.mark.slow(seconds=30)
def test_ddpg_with_her_learns_to_reach_on_the_sparse_reward_where_ddpg_alone_does_not():
    """Three seeds as a stack, 5000 steps each, with HER ("future", k = 4) and without; each policy scored on the
    same 50 episodes.  Measured: HER 0.36, 0.58, 0.66 (median 0.58), DDPG alone 0.12, 0.02, 0.10; on seeds 3-5,
    HER 0.56, 0.44, 0.74 and DDPG alone 0.14, 0.06, 0.04."""
    scores = {}
    for strategy in ("future", None):
        agents = ddpg.train_seeds(REACH_ONCE, ddpg.Config(**LEARN, her=strategy), seeds=[0, 1, 2], total_steps=5000)
        scores[strategy] = [greedy_success(agent, REACH_ONCE) for agent in agents]
    with_her, alone = np.median(scores["future"]), np.median(scores[None])
    assert with_her >= 0.35 and with_her >= alone + 0.2, scores
