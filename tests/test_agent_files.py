"""An agent's file is not trusted: every field and array is checked before it is used or allocated, each defect is
one ``ValueError`` line naming the field, and ``save`` never replaces a file that is not an agent of twolink-edu."""

import io
import json
import zipfile

import numpy as np
import pytest
from numpy.lib import format as npy

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo

REACH = "twolink_edu/Reach-v0"
LEARNERS = {
    "ddpg": (ddpg, ddpg.Config(hidden_sizes=(8,), learning_starts=20, max_episode_steps=30), "actor"),
    "a3c": (a3c, a3c.Config(hidden_sizes=(8,), workers=1, parallel=False, max_episode_steps=30), "policy"),
    "ppo": (ppo, ppo.Config(hidden_sizes=(8,), workers=1, parallel=False, max_episode_steps=30), "policy"),
}


@pytest.fixture(params=list(LEARNERS))
def saved(request, tmp_path):
    """A trained agent's file, its learner and the name of its first weights."""
    learner, cfg, weights = LEARNERS[request.param]
    path = learner.train(REACH, cfg, seed=0, episodes=1).save(tmp_path / "agent.npz")
    return path, learner, weights


def members(path) -> tuple[dict, dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(str(arrays.pop("__agent__"))), arrays


def rewrite(path, record: dict, arrays: dict[str, np.ndarray]) -> None:
    np.savez(path, __agent__=np.array(json.dumps(record)), **arrays)


def test_a_record_that_implies_huge_networks_is_refused_before_anything_is_made(saved):
    path, learner, _ = saved
    record, arrays = members(path)
    record["config"]["hidden_sizes"] = [200_000, 200_000]
    rewrite(path, record, arrays)
    with pytest.raises(ValueError, match=r"hidden_sizes \[200000, 200000\].*implies .* floats, more than"):
        learner.Agent.load(path)


def test_an_array_whose_header_claims_149_gib_is_refused_from_its_header(saved):
    """The member's header says 20e9 float64s (149 GiB); its data is a few bytes. Only the header is read."""
    path, learner, weights = saved
    record, arrays = members(path)
    rewrite(path, record, {k: v for k, v in arrays.items() if k != weights})
    header = io.BytesIO()
    npy.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (20_000_000_000,)})
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr(f"{weights}.npy", header.getvalue() + b"\0" * 64)
    with pytest.raises(ValueError, match=rf"the array '{weights}' is float64 of shape \(20000000000,\); .* needs"):
        learner.Agent.load(path)


def test_a_missing_array_is_named(saved):
    path, learner, weights = saved
    record, arrays = members(path)
    rewrite(path, record, {k: v for k, v in arrays.items() if k != weights})
    with pytest.raises(ValueError, match=rf"lacks the array '{weights}'"):
        learner.Agent.load(path)


def test_values_that_are_not_an_object_or_a_field_of_the_wrong_kind_are_named(saved):
    path, learner, _ = saved
    record, arrays = members(path)
    rewrite(path, {**record, "values": "nope"}, arrays)
    with pytest.raises(ValueError, match="the record's values must be a JSON object, got str"):
        learner.Agent.load(path)
    field = "rng_noise" if learner is ddpg else "worker_stats"
    rewrite(path, {**record, "values": {**record["values"], field: "nope"}}, arrays)
    with pytest.raises(ValueError, match=rf"values\.{field} must be"):
        learner.Agent.load(path)


def test_bad_spaces_and_a_bad_config_are_named(saved):
    path, learner, _ = saved
    record, arrays = members(path)
    rewrite(path, {**record, "obs_dim": "seven"}, arrays)
    with pytest.raises(ValueError, match="obs_dim must be a whole number"):
        learner.Agent.load(path)
    rewrite(path, {**record, "action_high": record["action_low"]}, arrays)
    with pytest.raises(ValueError, match="each low < its high"):
        learner.Agent.load(path)
    rewrite(path, {**record, "config": {**record["config"], "gamma": "high"}}, arrays)
    with pytest.raises(ValueError, match=r"config is not a valid one .*gamma"):
        learner.Agent.load(path)


def test_nan_weights_are_refused(saved):
    path, learner, weights = saved
    record, arrays = members(path)
    arrays[weights][3] = np.nan
    rewrite(path, record, arrays)
    with pytest.raises(ValueError, match=rf"the array '{weights}' holds NaN or infinite values"):
        learner.Agent.load(path)


def test_a_replay_pointer_outside_the_buffer_is_refused(tmp_path):
    path = ddpg.train(REACH, LEARNERS["ddpg"][1], seed=0, episodes=1).save(tmp_path / "a.npz", replay=True)
    record, arrays = members(path)
    arrays["replay_ptr_size"] = np.array([10**9, 5])
    rewrite(path, record, arrays)
    with pytest.raises(ValueError, match=r"replay_ptr_size \(1000000000, 5\) must be"):
        ddpg.Agent.load(path)


@pytest.mark.parametrize("name,content", [("notes.txt", b"my notes"), ("data.npz", None)])
def test_save_never_replaces_a_file_that_is_not_an_agent(tmp_path, name, content):
    target = tmp_path / name
    if content is None:
        np.savez(target, x=np.arange(3))  # someone's arrays, not an agent
        content = target.read_bytes()
    else:
        target.write_bytes(content)
    agent = ddpg.Agent.new(REACH, LEARNERS["ddpg"][1])
    with pytest.raises(ValueError, match=r"exists and is not an agent saved by twolink-edu.*another path or remove"):
        agent.save(target)
    assert target.read_bytes() == content
    again = agent.save(tmp_path / "agent.npz")
    agent.save(again)  # an agent file of ours is replaced
    np.testing.assert_array_equal(ddpg.Agent.load(again).act(np.zeros(7)), agent.act(np.zeros(7)))
