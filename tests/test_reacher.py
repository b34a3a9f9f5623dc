"""The comparison on Gymnasium's Reacher-v5 (chapter 11): its record, its table and its command line."""

import json

import numpy as np
import pytest

from twolink_edu import reacher

pytest.importorskip("stable_baselines3")


def test_sb3_settings_are_sb3s_defaults():
    import gymnasium as gym
    import torch
    from stable_baselines3 import TD3

    torch.set_num_threads(1)
    model = TD3("MlpPolicy", gym.make(reacher.ENV_ID), device="cpu")
    cfg = reacher.sb3_settings()
    assert (cfg.batch_size, cfg.tau, cfg.gamma, cfg.learning_starts) == (
        model.batch_size,
        model.tau,
        model.gamma,
        model.learning_starts,
    )
    assert cfg.lr_actor == cfg.lr_critic == model.learning_rate
    assert list(cfg.hidden_sizes) == model.policy.net_arch  # the actor's and the critics' hidden layers
    assert cfg.replay_size == model.buffer_size
    assert cfg.sigma_start == cfg.sigma_end == reacher.NOISE_STD  # constant Gaussian noise, as SB3's


def test_a_small_comparison_records_every_learner_and_seed(tmp_path):
    learners = ("SB3 TD3", "ours: DDPG, SB3's settings")
    record = reacher.measure(steps=150, seeds=(0, 1), learners=learners, eval_episodes=2, report=lambda line: None)
    assert [(r["seed"], r["learner"]) for r in record["runs"]] == [(s, name) for s in (0, 1) for name in learners]
    for r in record["runs"]:
        assert len(r["eval_returns"]) == 2 and np.isfinite(r["eval_return"]) and r["eval_return"] < 0
        assert len(r["train_returns"]) == 3  # 150 steps: three episodes of 50
        assert r["wall_s"] > 0 and r["core_s"] > 0
    path = tmp_path / "reacher.json"
    path.write_text(json.dumps(record))
    lines = reacher.table(reacher.read(path))
    assert len(lines) == 1 + len(learners) and all(name in "\n".join(lines) for name in learners)


def test_the_same_seed_gives_our_learner_the_same_numbers():
    a = reacher.run_one("ours: DDPG, SB3's settings", 3, steps=150, eval_episodes=1)
    b = reacher.run_one("ours: DDPG, SB3's settings", 3, steps=150, eval_episodes=1)
    assert a["train_returns"] == b["train_returns"] and a["eval_returns"] == b["eval_returns"]


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(tmp_path), "--steps", "10"])
    assert stop.value.code == 2 and "is a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(tmp_path / "r.json"), "--steps", "0"])
    assert stop.value.code == 2
    bad = tmp_path / "damaged.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match=r"python -m twolink_edu.reacher --out"):
        reacher.read(bad)
    with pytest.raises(ValueError, match="unknown learner"):
        reacher.train("SB3 SAC", 0, 10)


def test_runs_in_processes_of_their_own_give_the_same_record_order():
    learners = ("ours: DDPG, SB3's settings", "ours: A3C, Fig. 6 settings")  # A3C starts workers of its own
    record = reacher.measure(steps=100, seeds=(0,), learners=learners, eval_episodes=1, report=lambda _: None, jobs=2)
    assert [r["learner"] for r in record["runs"]] == list(learners)
    assert "2 run(s) at a time" in record["how"]
    alone = reacher.run_one(learners[0], 0, steps=100, eval_episodes=1)
    assert record["runs"][0]["train_returns"] == alone["train_returns"]  # the same numbers in a process of its own


def test_an_interrupted_record_keeps_its_runs_and_resumes_with_the_missing_ones(tmp_path):
    path, first, second = tmp_path / "reacher.json", "ours: DDPG, SB3's settings", "ours: DDPG, Fig. 6 settings"
    written = []
    record = reacher.measure(steps=100, seeds=(0,), learners=(first,), eval_episodes=1, out=path,
                             report=lambda _: written.append(len(reacher.read(path)["runs"])))  # fmt: skip
    assert written == [1] and record["complete"] and reacher.read(path)["runs"] == record["runs"]
    partial = {**record, "planned": record["planned"] + [[second, 0]], "complete": False}
    assert reacher.table(partial)[-1] == "(1 of the 2 planned runs finished; the others are not here)"
    lines = []
    again = reacher.measure(steps=100, seeds=(0,), learners=(first, second), eval_episodes=1, out=path,
                            resume=True, report=lines.append)  # fmt: skip
    assert len(lines) == 1 and second in lines[0]  # only the missing run trained
    assert [r["learner"] for r in again["runs"]] == [first, second] and again["complete"]
    assert again["runs"][0] == record["runs"][0]  # the kept run, as it was, with where it was made
    assert set(again["runs"][1]["made"]) == {"git_commit", "git_dirty", "finished"}


def test_a_resumed_record_keeps_where_each_run_was_made_and_the_table_says_so(tmp_path):
    path, first, second = tmp_path / "reacher.json", "ours: DDPG, SB3's settings", "ours: DDPG, Fig. 6 settings"
    record = reacher.measure(steps=100, seeds=(0,), learners=(first,), eval_episodes=1, out=path, report=print)
    old = {**record, "runs": [{k: v for k, v in r.items() if k != "made"} for r in record["runs"]]}
    old["provenance"] = {**old["provenance"], "git_commit": "0123456789abcdef", "git_dirty": False, "finished": "then"}
    path.write_text(json.dumps(old))  # a record written before runs carried their own provenance
    again = reacher.measure(steps=100, seeds=(0,), learners=(first, second), eval_episodes=1, out=path,
                            resume=True, report=print)  # fmt: skip
    assert again["runs"][0]["made"] == {"git_commit": "0123456789abcdef", "git_dirty": False, "finished": "then"}
    assert again["runs"][1]["made"]["git_commit"] == again["provenance"]["git_commit"]
    made = f"runs made at commits 0123456 (1 run), {again['provenance']['git_commit'][:7]} (1 run)"
    assert made in reacher.table(reacher.read(path))


def test_the_command_never_replaces_a_file_it_did_not_make_or_a_record_without_resume(tmp_path, capsys):
    mine = tmp_path / "notes.json"
    mine.write_text('{"my": "notes"}')
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(mine)])
    assert stop.value.code == 2 and "is not a Reacher record: it is left as it is" in capsys.readouterr().err
    assert mine.read_text() == '{"my": "notes"}'
    path = tmp_path / "reacher.json"
    one = {
        "steps": 100,
        "seeds": (0,),
        "learners": ("ours: DDPG, Fig. 6 settings",),
        "out": path,
        "eval_episodes": reacher.EVAL_EPISODES,
        "report": lambda _: None,
    }  # the evaluation set of the command
    reacher.measure(**one)
    kept = path.read_text()
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(path), "--steps", "100"])
    assert stop.value.code == 2 and "pass --resume" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(path), "--resume"])  # the default budget, not the record's 100 steps
    assert stop.value.code == 2 and "resume it with --steps 100" in capsys.readouterr().err
    assert path.read_text() == kept
    again = reacher.measure(**one, resume=True)
    assert path.read_text() == kept and again["runs"] == json.loads(kept)["runs"]  # nothing to train: left as it was
    lines = reacher.table(again)
    assert "(one seed)" in lines[1] and lines[1].endswith("(last 2)")  # 100 steps: two training episodes


def test_an_interrupted_command_says_in_one_line_what_it_kept_and_how_to_go_on(tmp_path, capsys, monkeypatch):
    path, measure = tmp_path / "reacher.json", reacher.measure

    def interrupted(*args, out, **kwargs):
        measure(steps=100, seeds=(0,), learners=("ours: DDPG, Fig. 6 settings",), eval_episodes=1, out=out,
                        report=lambda _: None)  # fmt: skip
        raise KeyboardInterrupt

    monkeypatch.setattr(reacher, "measure", interrupted)
    with pytest.raises(SystemExit) as stop:
        reacher.main(["--out", str(path), "--steps", "100"])
    err = capsys.readouterr().err
    assert stop.value.code == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert f"1 finished run(s) are kept in {path}" in err
    assert err.strip().endswith(f"python -m twolink_edu.reacher --out {path} --steps 100 --resume"), err


def test_the_tables_intervals_stay_within_the_returns_reacher_can_give():
    runs = [{"learner": "ours: A3C, Fig. 6 settings", "seed": s, "eval_return": v, "train_returns": [v]}
            for s, v in enumerate([-38.3, -98.9, -106.1, -10.0, -1.0])]  # fmt: skip
    row = reacher.table({"runs": runs, "planned": []})[1]
    lo, hi = row.split("[")[1].split("]")[0].split(",")
    assert float(hi) == 0.0 and float(lo) < -100  # a t-interval of these would reach above 0
