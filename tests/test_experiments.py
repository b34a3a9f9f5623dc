"""The experiments of Figs. 6 and 7: stored runs with provenance, resume, damaged files, the band plots."""

import json

import numpy as np
import pytest

from twolink_edu import experiments, runs
from twolink_edu.algos import a3c, ddpg
from twolink_edu.algos.common import History
from twolink_edu.cli import main
from twolink_edu.experiments import Curve
from twolink_edu.plots import seed_band
from twolink_edu.runs import RESULTS_DIR, DamagedRun, load

TINY = {
    "fig6": {
        "DDPG": Curve(ddpg, ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)),
        "A3C": Curve(a3c, a3c.Config(hidden_sizes=(16,), workers=2, max_episode_steps=40)),
    },
    "fig7": {"parameter noise": Curve(ddpg, ddpg.Config(hidden_sizes=(16,), noise="param", max_episode_steps=40))},
}


@pytest.fixture
def tiny(monkeypatch):
    for figure, curves in TINY.items():
        monkeypatch.setitem(experiments.EXPERIMENTS, figure, curves)


def test_a_stored_run_has_its_history_and_provenance(tiny, tmp_path):
    path = experiments.run("fig6", "DDPG", seed=1, episodes=3, out_dir=tmp_path, eval_episodes=2)
    stored = load(path)
    assert len(stored.history) == 3 and stored.meta["seed"] == 1
    prov = stored.meta["provenance"]
    assert {"twolink_edu", "git_commit", "git_dirty", "numpy", "python"} <= set(prov)
    assert stored.trained_here  # made on this machine: it repeats bit for bit here
    prov["platform"] = {**prov["platform"], "cpu": "another CPU"}
    assert not stored.trained_here
    assert stored.meta["config"]["hidden_sizes"] == [16]
    assert stored.meta["wall_time_s"] > 0 and 0.0 <= stored.meta["evaluation"]["success_rate"] <= 1.0
    json.loads(path.read_text())  # strict JSON (no NaN)
    assert "NaN" not in path.read_text()
    assert not list(tmp_path.glob(".*.tmp")) and not list((tmp_path / ".checkpoints").glob("*.npz"))


def test_stored_runs_repeat_the_training_numbers(tiny, tmp_path):
    """The first episodes of a stored run are what training with its seed and config gives again."""
    stored = load(experiments.run("fig6", "DDPG", seed=0, episodes=3, out_dir=tmp_path, eval_episodes=1))
    again = ddpg.train(experiments.ENV_ID, TINY["fig6"]["DDPG"].cfg, seed=0, episodes=2)
    np.testing.assert_array_equal(stored.history["return"][:2], again.history["return"])


def test_damaged_and_foreign_files_give_clear_errors(tiny, tmp_path):
    path = experiments.run("fig6", "DDPG", seed=0, episodes=2, out_dir=tmp_path, eval_episodes=1)
    path.with_suffix(".npz").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="cannot be read.*--resume"):
        load(path)
    foreign = tmp_path / "other.json"
    foreign.write_text(json.dumps({"schema": "someone-else/1"}))
    with pytest.raises(ValueError, match="schema"):
        load(foreign)


def test_reproduce_keeps_finished_runs_and_never_overwrites(tiny, tmp_path):
    runs = experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path, progress=False, eval_episodes=1)
    assert [len(v) for v in runs["fig7"].values()] == [2]
    assert not (tmp_path / ".checkpoints").exists()  # every run finished: no empty folder of checkpoints is left
    first = (tmp_path / "fig7_parameter-noise_seed0.json").read_text()
    experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path, progress=False)  # kept, not retrained
    assert (tmp_path / "fig7_parameter-noise_seed0.json").read_text() == first
    with pytest.raises(ValueError, match="never overwritten"):
        experiments.reproduce(["fig7"], seeds=2, episodes=3, out_dir=tmp_path, progress=False)
    assert (tmp_path / "fig7_parameter-noise_seed0.json").read_text() == first
    (tmp_path / "fig7_parameter-noise_seed1.npz").write_bytes(b"damaged")
    with pytest.raises(DamagedRun, match="fig7_parameter-noise_seed1.*--resume"):
        experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path, progress=False)
    # what the message says to do: --resume moves the damaged run's files aside, then trains it again
    experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path, resume=True, progress=False, eval_episodes=1)
    load(tmp_path / "fig7_parameter-noise_seed1.json")  # trained again
    assert (tmp_path / "damaged" / "fig7_parameter-noise_seed1.npz").read_bytes() == b"damaged"  # kept
    assert (tmp_path / "fig7_parameter-noise_seed0.json").read_text() == first  # the sound run untouched
    with pytest.raises(ValueError, match="unknown experiment"):
        experiments.reproduce(["fig9"], out_dir=tmp_path)


def test_a_resumed_run_records_its_whole_training_time(tiny, tmp_path, monkeypatch):
    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40, checkpoint_every=1)
    monkeypatch.setitem(experiments.EXPERIMENTS["fig6"], "DDPG", Curve(ddpg, cfg))
    checkpoint = tmp_path / ".checkpoints" / "fig6_ddpg_seed0_4.npz"
    checkpoint.parent.mkdir()
    before = ddpg.train(experiments.ENV_ID, cfg, seed=0, episodes=2, checkpoint=checkpoint)  # interrupted after 2
    stored = load(experiments.run("fig6", "DDPG", seed=0, episodes=4, out_dir=tmp_path, eval_episodes=1))
    assert stored.meta["provenance"]["resumed_from_checkpoint"]
    np.testing.assert_array_equal(stored.history["wall_time"][:2], before.history["wall_time"])
    assert stored.meta["wall_time_s"] == stored.wall_time_s == stored.history["wall_time"][-1]
    assert stored.wall_time_s > before.history["wall_time"][-1]
    stored.meta["wall_time_s"] = 0.1  # as an earlier version stored a resumed run: the history still has the whole
    assert stored.wall_time_s == stored.history["wall_time"][-1]


def test_an_interrupted_run_needs_resume(tiny, tmp_path):
    checkpoints = tmp_path / ".checkpoints"
    checkpoints.mkdir()
    (checkpoints / "fig7_parameter-noise_seed0_2.npz").write_bytes(b"a checkpoint")
    with pytest.raises(ValueError, match="interrupted run: pass --resume"):
        experiments.reproduce(["fig7"], seeds=1, episodes=2, out_dir=tmp_path, progress=False)


def test_figures_draw_the_runs_asked_for_and_mark_small_ones(tiny, tmp_path):
    from twolink_edu.book.figures import figure_7

    experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path, progress=False, eval_episodes=1)
    assert "SMALL RUN (1 seed(s) x 2 episodes)" in figure_7(tmp_path, seeds=1).get_suptitle()
    assert "SMALL RUN (2 seed(s)" in figure_7(tmp_path).get_suptitle()
    with pytest.raises(ValueError, match="no stored runs"):
        figure_7(tmp_path, episodes=2000)


def test_cli_reproduce_trains_stores_and_draws(tiny, tmp_path):
    out = tmp_path / "figs"
    assert (
        main(
            [
                "reproduce",
                "fig6",
                "--seeds",
                "1",
                "--episodes",
                "2",
                "--results",
                str(tmp_path / "r"),
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert (out / "fig6.png").stat().st_size > 1000
    assert sorted(p.name for p in (tmp_path / "r").glob("*.json")) == ["fig6_a3c_seed0.json", "fig6_ddpg_seed0.json"]
    assert (
        main(
            [
                "reproduce",
                "fig7",
                "--results",
                str(tmp_path / "empty"),
                "--out",
                str(out),
                "--no-progress",
                "--episodes",
                "0",
            ]
        )
        == 2
    )


def test_a_curve_on_another_arm_trains_is_evaluated_and_stored_with_that_arm(monkeypatch, tmp_path):
    """A curve's environment (here links of 90 and 110) goes into its stored run; the run's agent is rebuilt on it."""
    from twolink_edu.evaluation import evaluate

    arm = {"task": {"l1": 90.0, "l2": 110.0}}
    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    monkeypatch.setitem(experiments.EXPERIMENTS, "fig6", {"DDPG": Curve(ddpg, cfg, env_kwargs=arm)})
    path = experiments.run("fig6", "DDPG", seed=0, episodes=2, out_dir=tmp_path, eval_episodes=3)
    stored = load(path)
    assert stored.meta["env"] == {"id": "twolink_edu/Reach-v0", "kwargs": arm}
    env = stored.env()
    assert (env.unwrapped.task.l1, env.unwrapped.task.l2) == (90.0, 110.0)
    again = evaluate(stored.agent().act, stored.env, episodes=3)
    assert again.mean_return == pytest.approx(stored.meta["evaluation"]["mean_return"])
    monkeypatch.setitem(experiments.EXPERIMENTS, "fig6", {"DDPG": Curve(ddpg, cfg)})  # the nominal arm now
    with pytest.raises(ValueError, match="another config"):
        experiments.pending(["fig6"], 1, 2, tmp_path, resume=False)


def test_seed_band():
    rng = np.random.default_rng(0)
    histories = []
    for _ in range(5):
        h = History(("return", "success"))
        for x in rng.normal(size=50):
            h.append(**{"return": x, "success": 0.0})
        histories.append(h)
    mean, lo, hi = seed_band(histories, window=10)
    assert mean.shape == (50,) and np.all(lo <= mean + 1e-12) and np.all(mean <= hi + 1e-12)
    same = [histories[0]] * 3
    mean, lo, hi = seed_band(same, window=10)
    np.testing.assert_allclose(lo, hi)


def test_the_head_of_a_history_is_its_first_episodes_and_leaves_it_whole():
    h = History(("return", "success"))
    for x in range(5):
        h.append(**{"return": x, "success": 1.0})
    first = h.head(3)
    assert list(first["return"]) == [0, 1, 2] and len(first) == 3 and len(h) == 5
    first.append(**{"return": 9, "success": 0.0})
    assert len(h) == 5  # a copy, not a view


# --- a damaged store: one clear line naming the file, exit code 2 in the CLI ---------------------------
def _damage_npz_truncated(run):
    npz = run.with_suffix(".npz")
    npz.write_bytes(npz.read_bytes()[:100])


def _damage_npz_empty(run):
    run.with_suffix(".npz").write_bytes(b"")


def _damage_npz_missing(run):
    run.with_suffix(".npz").unlink()


def _damage_json_list(run):
    run.write_text("[1, 2, 3]")


def _damage_json_truncated(run):
    run.write_text(run.read_text()[:50])


def _damage_json_without(key):
    def damage(run):
        meta = json.loads(run.read_text())
        del meta[key]
        run.write_text(json.dumps(meta))

    damage.__name__ = f"_damage_json_without_{key}"
    return damage


def _damage_npz_without_success(run):
    npz = run.with_suffix(".npz")
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files if k != "success"}
    np.savez(npz, **arrays)


def _damage_npz_wrong_length(run):
    npz = run.with_suffix(".npz")
    with np.load(npz) as data:
        arrays = {k: data[k][:-1] for k in data.files}
    np.savez(npz, **arrays)


DAMAGES = [
    (_damage_npz_truncated, "damaged"),
    (_damage_npz_empty, "damaged"),
    (_damage_npz_missing, "missing"),
    (_damage_json_list, "JSON list"),
    (_damage_json_truncated, "not valid JSON"),
    (_damage_json_without("config"), "'config'"),
    (_damage_json_without("evaluation"), "'evaluation'"),
    (_damage_npz_without_success, "lacks 'success'"),
    (_damage_npz_wrong_length, "shape"),
]


@pytest.fixture
def shipped_copy(tmp_path, monkeypatch):
    """A copy of the shipped Fig. 6 runs standing in for the package's own store."""
    store = tmp_path / "shipped"
    store.mkdir()
    for p in RESULTS_DIR.glob("fig6_*"):
        (store / p.name).write_bytes(p.read_bytes())
    monkeypatch.setattr(runs, "RESULTS_DIR", store)
    return store


@pytest.mark.parametrize("damage,what", DAMAGES, ids=lambda d: getattr(d, "__name__", str(d)).removeprefix("_damage_"))
def test_a_damaged_store_gives_one_clear_line(shipped_copy, tmp_path, capsys, damage, what):
    run = shipped_copy / "fig6_ddpg_seed2.json"
    damage(run)
    with pytest.raises(DamagedRun, match=what) as err:
        load(run)
    # the package's own store: the remedy restores it (a reinstall, or git), it never trains into it
    assert str(run) in str(err.value) and "reinstall" in str(err.value) and "\n" not in str(err.value)
    before = sorted(p.name for p in shipped_copy.iterdir())
    assert main(["reproduce", "fig6", "--out", str(tmp_path / "figs"), "--no-progress"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twolink-edu: error: stored run") and str(run) in lines[0], lines
    assert sorted(p.name for p in shipped_copy.iterdir()) == before  # nothing trained, nothing written
    assert not (tmp_path / "figs" / "fig6.png").exists()


def test_the_shipped_runs_are_drawn_without_training(shipped_copy, tmp_path, capsys):
    before = {p.name: p.stat().st_mtime_ns for p in shipped_copy.iterdir()}
    assert main(["reproduce", "fig6", "--out", str(tmp_path / "figs"), "--no-progress"]) == 0
    assert (tmp_path / "figs" / "fig6.png").stat().st_size > 1000
    assert {p.name: p.stat().st_mtime_ns for p in shipped_copy.iterdir()} == before
    assert main(["reproduce", "fig6", "--seeds", "6", "--out", str(tmp_path / "figs"), "--no-progress"]) == 2
    assert "--results DIR" in capsys.readouterr().err


def test_a_stack_of_seeds_stores_each_seed_with_its_weights_and_the_weights_act_again(tiny, tmp_path):
    """Seeds trained as one stack give the runs each seed gives alone; the stored weights re-score to the evaluation."""
    from twolink_edu.evaluation import evaluate

    paths = experiments.run_seeds("fig6", "DDPG", [0, 2], episodes=3, out_dir=tmp_path, eval_episodes=3)
    alone = load(experiments.run("fig6", "DDPG", seed=2, episodes=3, out_dir=tmp_path / "a", eval_episodes=3))
    stored = [load(p) for p in paths]
    assert [s.meta["seed"] for s in stored] == [0, 2]
    trained_with = stored[1].meta["provenance"]["trained_with"]
    assert trained_with["seeds"] == [0, 2]
    # each seed's wall time is its share: the two shares add up to the stack's elapsed time (less set-up and scoring)
    shares = sum(s.meta["wall_time_s"] for s in stored)
    assert 0.5 * trained_with["stack_elapsed_s"] < shares <= trained_with["stack_elapsed_s"]
    np.testing.assert_allclose(stored[1].history["return"], alone.history["return"], rtol=1e-6)
    for run in (*stored, alone):
        agent = run.agent()
        result = evaluate(agent.act, experiments.ENV_ID, episodes=3)
        assert result.mean_return == pytest.approx(run.meta["evaluation"]["mean_return"], rel=1e-9)
    a3c_run = load(experiments.run("fig6", "A3C", seed=0, episodes=2, out_dir=tmp_path, eval_episodes=2))
    assert evaluate(a3c_run.agent().act, experiments.ENV_ID, episodes=2).mean_return == pytest.approx(
        a3c_run.meta["evaluation"]["mean_return"], rel=1e-9
    )
    paths[0].with_suffix(".weights.npz").unlink()
    with pytest.raises(DamagedRun, match="no weights"):
        stored[0].agent()


def test_reproduce_trains_each_ddpg_curve_as_stacks_spread_over_the_jobs():
    todo = [("fig6", "DDPG", s) for s in range(5)] + [("fig6", "A3C", s) for s in range(2)]
    todo += [("fig7", "parameter noise", s) for s in range(5)]
    tasks = experiments.stacks(todo, jobs=2)
    assert ("fig7", "parameter noise", (0, 2, 4)) == tasks[0]  # the longest first
    assert ("fig6", "DDPG", (1, 3)) in tasks and ("fig6", "A3C", (1,)) in tasks and ("fig6", "A3C", (0,)) in tasks
    assert sorted(s for t in tasks for s in t[2]) == sorted(s for *_, s in todo)
    assert experiments.stacks(todo, jobs=1)[0] == ("fig7", "parameter noise", (0, 1, 2, 3, 4))


def test_reproduce_on_a_local_ray_cluster_writes_the_same_stored_runs(tiny, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'twolink-edu[ray]')")
    local = experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path / "local", progress=False,
                                  eval_episodes=1, jobs=2)  # fmt: skip
    remote = experiments.reproduce(["fig7"], seeds=2, episodes=2, out_dir=tmp_path / "ray", progress=False,
                                   eval_episodes=1, jobs=2, executor="ray")  # fmt: skip
    assert not ray.is_initialized()  # the local cluster it started is stopped again
    for a, b in zip(local["fig7"]["parameter noise"], remote["fig7"]["parameter noise"], strict=True):
        np.testing.assert_array_equal(a.history["return"], b.history["return"])
        assert a.meta["evaluation"] == b.meta["evaluation"]
    names = sorted(p.name for p in (tmp_path / "ray").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "local").iterdir() if not p.name.startswith("."))
    with pytest.raises(ValueError, match="executor"):
        experiments.reproduce(["fig7"], out_dir=tmp_path, executor="dask")


def test_dppo_seeds_train_as_one_stack_and_are_stored_each(tiny, tmp_path, monkeypatch):
    from twolink_edu.algos import ppo

    cfg = ppo.Config(hidden_sizes=(16,), workers=2, rollout_steps=32, max_episode_steps=40)
    monkeypatch.setitem(experiments.EXPERIMENTS["fig6"], "DPPO", Curve(ppo, cfg))
    paths = experiments.run_seeds("fig6", "DPPO", [1, 0], episodes=4, out_dir=tmp_path, eval_episodes=2)
    stored = [load(p) for p in paths]
    assert [s.meta["provenance"]["trained_with"]["seeds"] for s in stored] == [[1, 0], [1, 0]]
    alone = ppo.train(experiments.ENV_ID, cfg, seed=0, episodes=4)
    np.testing.assert_allclose(stored[1].history["return"], alone.history["return"], rtol=1e-9)
    assert stored[1].agent().act(np.zeros(7)) == pytest.approx(alone.act(np.zeros(7)), rel=1e-6)


def test_the_sound_reward_and_mismatched_arm_experiments_are_the_papers_curves_on_other_environments():
    from twolink_edu.envs import REACH_SOUND_ID

    paper = {**experiments.EXPERIMENTS["fig6"], **experiments.EXPERIMENTS["fig7"]}
    sound = experiments.EXPERIMENTS["sound"]
    assert list(sound) == list(paper) and all(c.env == REACH_SOUND_ID for c in sound.values())
    assert all(sound[name].cfg == paper[name].cfg for name in paper)  # only the reward differs
    for curve in experiments.EXPERIMENTS["mismatch"].values():
        assert curve.cfg == ddpg.Config() and (curve.env, curve.env_kwargs) != (experiments.ENV_ID, {})


def test_figs_6_and_7_in_three_dimensions_are_the_papers_curves_on_the_spatial_arm():
    from twolink_edu.envs import REACH_3D_ID

    for figure in ("fig6", "fig7"):
        paper, spatial = experiments.EXPERIMENTS[figure], experiments.EXPERIMENTS[f"{figure}_3d"]
        assert list(spatial) == list(paper) and all(c.env == REACH_3D_ID for c in spatial.values())
        assert all(
            spatial[name].cfg == paper[name].cfg and spatial[name].learner is paper[name].learner for name in paper
        )


def test_the_learners_are_declared_once_and_found_by_name():
    from twolink_edu.algos import a3c, ddpg, ppo, registry

    assert {n: registry.get(n) for n in registry.LEARNERS} == {"ddpg": ddpg, "a3c": a3c, "ppo": ppo}
    assert [registry.stacks(m) for m in (ddpg, a3c, ppo)] == [True, False, True]  # DDPG and DPPO train stacks
    assert registry.name_of(ppo) == "ppo"
    with pytest.raises(ValueError, match="no learner 'sac': the learners are ddpg, a3c, ppo"):
        registry.get("sac")


def test_the_speed_up_line_names_each_time_and_says_when_the_cores_were_busy(monkeypatch):
    from twolink_edu.book import trained

    monkeypatch.setattr(trained.os, "cpu_count", lambda: 2)
    idle = trained.speed_up("200 episodes", ("1 worker", 21.0), ("2 worker processes", 11.0), load_before=0.1)
    assert idle == (
        "200 episodes: 1 worker 21.0 s, 2 worker processes 11.0 s; 2 worker processes 1.91x as fast as 1 worker"
    )
    busy = trained.speed_up("200 episodes", ("1 worker", 20.6), ("2 worker processes", 21.5), load_before=1.2)
    assert "slower, on this machine now" in busy
    assert "busy before the parallel run (load average 1.2 on 2 cores)" in busy
    assert trained.speed_up("x", ("a", 2.0), ("b", 1.0)) == "x: a 2.0 s, b 1.0 s; b 2.00x as fast as a"


def test_a_figure_with_no_runs_shipped_says_to_train_it_into_a_folder_of_ones_own(tmp_path, monkeypatch):
    monkeypatch.setitem(experiments.EXPERIMENTS, "fig8", {"DDPG": experiments.EXPERIMENTS["fig6"]["DDPG"]})
    with pytest.raises(ValueError, match=r"into a folder of yours with .*DIR` \(the paper's budget.*--quick`"):
        experiments.stored_runs("fig8")  # a figure none of whose runs ship (every experiment's do)
    with pytest.raises(ValueError, match=f"--results {tmp_path}`"):
        experiments.stored_runs("fig8", tmp_path)
