"""Every learner's Config is checked when it is made, before any training, naming the bad field."""

import time

import pytest

from twolink_edu.algos import a3c, ddpg, ppo

LEARNERS = {"ddpg": ddpg, "a3c": a3c, "ppo": ppo}
COMMON_BAD = [
    ("hidden_sizes", 200),
    ("hidden_sizes", ()),
    ("hidden_sizes", (200, 0)),
    ("hidden_sizes", (True,)),
    ("hidden_sizes", "200"),
    ("gamma", 1.5),
    ("gamma", True),
    ("lr_actor", 0.0),
    ("lr_critic", float("nan")),
    ("max_episode_steps", 0),
    ("max_episode_steps", 2.5),
    ("dtype", "float16"),
]
SPECIFIC_BAD = {
    "ddpg": [
        ("batch_size", True),
        ("batch_size", 0),
        ("sigma_decay", 2.0),
        ("sigma_decay", 0.0),
        ("sigma_end", 3.0),  # above sigma_start
        ("param_alpha", 1.0),
        ("layer_norm", "yes"),
        ("noise", "pink"),
        ("param_delta", -0.1),
        ("ou_sigma", -1.0),
    ],
    "a3c": [("entropy_beta", -0.01), ("n_steps", 0), ("workers", -1), ("parallel", 1), ("optimizer", "sgd")],
    "ppo": [("entropy_beta", -0.01), ("clip_eps", 0.0), ("gae_lambda", 1.5), ("minibatch_size", False)],
}
CASES = [(name, f, v) for name in LEARNERS for f, v in COMMON_BAD + SPECIFIC_BAD[name]]


@pytest.mark.parametrize("learner,field,value", CASES, ids=[f"{n}-{f}={v!r}" for n, f, v in CASES])
def test_bad_values_are_refused_at_construction(learner, field, value):
    with pytest.raises(ValueError, match=field):
        LEARNERS[learner].Config(**{field: value})


def test_hidden_sizes_given_as_a_list_become_a_tuple():
    assert ddpg.Config(hidden_sizes=[64, 64]).hidden_sizes == (64, 64)


def test_an_unwritable_checkpoint_is_refused_before_training(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    start = time.perf_counter()
    with pytest.raises(ValueError, match="cannot write"):
        ddpg.train("twolink_edu/Reach-v0", ddpg.Config(), episodes=2000, checkpoint=blocker / "run.npz")
    assert time.perf_counter() - start < 2  # no episode was trained


def test_checking_a_path_makes_no_folder_and_writing_the_file_makes_them(tmp_path):
    from twolink_edu.algos.loop import EpisodeLog, check_writable

    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        check_writable(tmp_path / "file" / "a" / "run.npz")
    check_writable(tmp_path / "new" / "deeper" / "run.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing made by looking
    log = EpisodeLog(tmp_path / "logs" / "episodes.csv")
    log.write({"seed": 0, "episode": 1, "return": -1.5})
    assert (tmp_path / "logs" / "episodes.csv").read_text().splitlines() == ["seed,episode,return", "0,1,-1.5"]


def test_a_record_command_refuses_an_out_path_that_names_a_folder_and_writes_nothing(tmp_path):
    """``--out results/`` means a folder: the command says so in one line (exit 2) before it measures anything."""
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "twolink_edu.book.wallclock", "--out", f"{tmp_path}/new/"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 2 and "ends in '/', a folder's name" in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not (tmp_path / "new").exists()
