"""A copied agent (``copy.deepcopy``, or a pickle round trip) is an agent of its own that works: it acts with its own
weights, follows ``set_weights`` and learns on, and the original is not touched by anything done to the copy."""

import copy
import pickle

import numpy as np
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.nn import MLP
from twolink_edu.optim import Adam

REACH = "twolink_edu/Reach-v0"
SMALL_DDPG = dict(hidden_sizes=(16, 16), learning_starts=50, max_episode_steps=60)
LEARNERS = {
    "ddpg": (ddpg, SMALL_DDPG),
    "ddpg-param": (ddpg, dict(SMALL_DDPG, noise="param", layer_norm=True)),
    "a3c": (a3c, dict(hidden_sizes=(16,), workers=1, parallel=False, max_episode_steps=60)),
    "ppo": (ppo, dict(hidden_sizes=(16,), workers=1, parallel=False, max_episode_steps=60, rollout_steps=64)),
}
COPIES = {"deepcopy": copy.deepcopy, "pickle": lambda agent: pickle.loads(pickle.dumps(agent))}
OBS = np.random.default_rng(0).uniform(-1, 1, size=(6, 7))


def trained(name: str):
    learner, settings = LEARNERS[name]
    return learner.train(REACH, learner.Config(**settings), seed=0, episodes=2)


def other_weights(agent) -> dict[str, np.ndarray]:
    """Weights unlike the agent's: each parameter scaled and shifted."""
    return {k: 1.5 * w + 0.1 for k, w in agent.weights().items()}


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize("name", list(LEARNERS))
def test_a_copied_agent_acts_with_its_own_weights_and_follows_set_weights(name, how):
    agent = trained(name)
    before = agent.act(OBS)
    clone = COPIES[how](agent)
    np.testing.assert_array_equal(clone.act(OBS), before)
    agent.set_weights(other_weights(agent))  # the original changes: the copy acts as before
    assert not np.array_equal(agent.act(OBS), before)
    np.testing.assert_array_equal(clone.act(OBS), before)
    new = other_weights(clone)
    clone.set_weights(new)  # the copy changes: it acts with its new weights, as an agent given them does
    learner, settings = LEARNERS[name]
    given = learner.Agent.new(REACH, learner.Config(**settings), seed=7)
    given.set_weights(new)
    np.testing.assert_array_equal(clone.act(OBS), given.act(OBS))
    assert not np.array_equal(clone.act(OBS), before)


@pytest.mark.parametrize("how", list(COPIES))
def test_a_copied_ddpg_agent_learns_on_as_the_original_does(how):
    """Both take the same learning steps: the same weights and the same optimiser statistics (the moments live in
    the optimiser's flat state, which the copy's own views must update)."""
    agent = trained("ddpg")
    clone = COPIES[how](agent)
    batch = agent.sample()
    for a in (agent, clone):
        a.learn({k: v.copy() for k, v in batch.items()})
        a.learn({k: v.copy() for k, v in batch.items()})
    for name in ("actor", "critic"):
        np.testing.assert_array_equal(clone.weights()[name], agent.weights()[name], err_msg=name)
    np.testing.assert_array_equal(clone.opt_actor.state, agent.opt_actor.state)
    np.testing.assert_array_equal(clone.act(OBS), agent.act(OBS))
    before = clone.act(OBS)
    agent.learn(batch)  # the original learns on alone: the copy stays
    np.testing.assert_array_equal(clone.act(OBS), before)


def test_a_copied_network_and_optimiser_are_views_of_their_own_arrays():
    net = MLP([3, 4, 2], np.random.default_rng(0))
    opt = Adam(net.size)
    clone, opt_clone = copy.deepcopy(net), copy.deepcopy(opt)
    for layer in clone.layers:
        for view in layer.params.values():
            assert np.shares_memory(view, clone.theta) and not np.shares_memory(view, net.theta)
    assert all(np.shares_memory(slot, opt_clone.state) for slot in opt_clone.slots)
