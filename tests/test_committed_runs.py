"""The committed runs are what their stored config and seed give again, on any machine.

What "the same numbers" can mean depends on the machine (the README says the same):

* On a machine with the platform fingerprint the run recorded (CPU, BLAS library and kernel,
  NumPy's SIMD paths; ``platform_fingerprint``), a re-run repeats it bit for bit:
  its first five episodes are compared to 1e-6.
* On any other machine, float results differ in the last bits (another BLAS kernel sums a
  matrix product in another order), and the difference grows chaotically once the networks
  learn: measured against the committed runs with OpenBLAS's Haswell, Sandybridge and Nehalem
  kernels and NumPy without AVX-512/AVX2, a return of episode 5 differed by up to 106 %.
  What holds everywhere is the start: DDPG's episodes before learning begins agree to 7e-7
  (compared to 1e-5), and the first episode that learns agrees to 8e-5 in its return and 3.2e-3
  in its last critic loss (compared to 1e-3 and 5e-2); DPPO's first three episodes agree to
  2.1e-6 (compared to 1e-4).  Those are still sharp: a change of the initialisation, the noise,
  the environment or the update moves them by far more.
* Beyond that, runs agree only statistically, over seeds (chapters 08-10).

A3C's workers update asynchronously, in an order the operating system decides: its runs
cannot be repeated step for step anywhere, and are only read here.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_edu import experiments
from twolink_edu.runs import RESULTS_DIR, load, run_name

RUNS = sorted(RESULTS_DIR.glob("*_seed*.json"))


def figure_of(path: Path) -> str:
    """The experiment a run's file belongs to, by its name (``fig6_3d_ddpg_seed0`` is ``fig6_3d``'s, not ``fig6``'s)."""
    return max((f for f in experiments.EXPERIMENTS if path.stem.startswith(f + "_")), key=len)


REPLAYED = [p for p in RUNS if figure_of(p) in experiments.SHIPPED or p.stem.endswith("_seed0")]
"""Every run of the paper's figures, and seed 0 of each curve of the further experiments (the same code; the spatial
arm's too)."""
SAME_PLATFORM_EPISODES = 5
PPO_EPISODES = 3
# The tolerances of the cross-machine check (see the module docstring for what was measured).
RTOL_BEFORE_LEARNING = 1e-5
RTOL_FIRST_LEARNING_RETURN = 1e-3
RTOL_FIRST_LEARNING_LOSS = 5e-2
RTOL_PPO = 1e-4
FORCE_PORTABLE = "TWOLINK_EDU_PORTABLE_REPLAY"  # set: use the cross-machine check even on the same platform


def test_the_committed_runs_ship_with_the_package():
    """Every shipped figure has all its curves x 5 seeds; every committed run is one of the experiments as defined."""
    stems = {p.stem for p in RUNS}
    for figure in experiments.SHIPPED:
        for curve in experiments.EXPERIMENTS[figure]:
            missing = [s for s in range(5) if run_name(figure, curve, s) not in stems]
            assert not missing, f"{figure} / {curve} lacks seeds {missing}"
    for path in RUNS:
        stored = load(path)
        meta = stored.meta
        spec = experiments.EXPERIMENTS[meta["figure"]][meta["curve"]]
        assert path.stem == run_name(meta["figure"], meta["curve"], meta["seed"]), path.name
        assert meta["episodes"] == 2000, path.name
        assert experiments.same_config(stored, spec.cfg), f"{path.name}: the experiment's config changed"
        assert stored.env_record == spec.env_record, f"{path.name}: the experiment's environment changed"


def _close(name: str, again: np.ndarray, stored: np.ndarray, rtol: float) -> None:
    np.testing.assert_allclose(again, stored, rtol=rtol, err_msg=f"{name} differs from the committed run")


def _same(name: str, again: np.ndarray, stored: np.ndarray) -> None:
    np.testing.assert_array_equal(again, stored, err_msg=f"{name} differs from the committed run")


@pytest.mark.parametrize("path", REPLAYED, ids=lambda p: p.stem)
def test_committed_runs_repeat_their_first_episodes(path):
    stored = load(path)
    meta, h = stored.meta, stored.history
    spec = experiments.EXPERIMENTS[meta["figure"]][meta["curve"]]
    assert experiments.same_config(stored, spec.cfg), "the experiment's config changed since this run"
    if meta["learner"] == "a3c":
        pytest.skip("asynchronous A3C runs are not repeatable step for step (DDPG and synchronous DPPO are)")
    same_platform = stored.trained_here and not os.environ.get(FORCE_PORTABLE)

    if same_platform:
        again = spec.learner.train(stored.env, spec.cfg, seed=meta["seed"], episodes=SAME_PLATFORM_EPISODES)
        n = SAME_PLATFORM_EPISODES
        _close("the returns", again.history["return"], h["return"][:n], 1e-6)
        _same("the lengths", again.history["length"], h["length"][:n])
    elif meta["learner"] == "ddpg":
        before = int(np.sum(h["steps"] <= spec.cfg.learning_starts))  # episodes that end before learning starts
        again = spec.learner.train(stored.env, spec.cfg, seed=meta["seed"], episodes=before + 1)
        a = again.history
        _close("a return before learning", a["return"][:before], h["return"][:before], RTOL_BEFORE_LEARNING)
        _same("the lengths", a["length"], h["length"][: before + 1])
        _same("the successes", a["success"], h["success"][: before + 1])
        _close(
            "the first learning episode's return", a["return"][before], h["return"][before], RTOL_FIRST_LEARNING_RETURN
        )
        _close(
            "the first learning episode's critic loss",
            a["critic_loss"][before],
            h["critic_loss"][before],
            RTOL_FIRST_LEARNING_LOSS,
        )
    else:  # PPO / DPPO: synchronous rounds
        again = spec.learner.train(stored.env, spec.cfg, seed=meta["seed"], episodes=PPO_EPISODES)
        _close("the returns", again.history["return"], h["return"][:PPO_EPISODES], RTOL_PPO)
        _same("the lengths", again.history["length"], h["length"][:PPO_EPISODES])


def test_every_committed_dppo_run_records_each_episode_at_the_env_step_where_it_ended():
    """The committed PPO/DPPO histories' steps are the true index (``python -m twolink_edu.book.ppo_steps`` corrected
    the rule they were recorded with), and say so in their JSON."""
    from twolink_edu.book.ppo_steps import true_steps

    found = [run for run in map(load, RUNS) if run.meta["learner"] == "ppo"]
    assert len(found) >= 15
    for run in found:
        cfg, h = run.meta["config"], run.history
        expected = true_steps(h["length"], h["worker"], cfg["rollout_steps"], cfg["workers"])
        np.testing.assert_array_equal(h["steps"], expected, err_msg=run.meta["curve"])
        assert run.meta["corrections"][-1]["by"] == "python -m twolink_edu.book.ppo_steps"


OTHER_MACHINE = {
    # OpenBLAS's SSE-only kernel and NumPy's baseline (SSE4.2) loops instead of AVX2/AVX-512: as different
    # from a modern x86-64 server as an x86-64 machine gets, without another machine.
    "OPENBLAS_CORETYPE": "Nehalem",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    FORCE_PORTABLE: "1",
}
HARDEST = ["fig6_ddpg_seed3", "fig7_parameter-noise_seed2", "fig7_action-noise_seed4", "fig6_dppo_seed3"]
"""The runs whose early numbers moved most between kernels (fig6_ddpg_seed3 failed the old bit-for-bit test)."""


INNER_PYTEST_SECONDS = 900
"""The limit of the inner pytest run below, on a loaded machine; the test's own limit is twice it."""


@pytest.mark.skipif(
    os.environ.get(FORCE_PORTABLE) is not None or __import__("platform").machine().lower() not in ("x86_64", "amd64"),
    reason="emulates another x86-64 machine by switching kernels (needs x86-64; not inside itself)",
)
@pytest.mark.timeout(2 * INNER_PYTEST_SECONDS)
def test_the_cross_machine_check_holds_with_other_floating_point_kernels():
    """The portable check passes when OpenBLAS and NumPy take other code paths, as on another CPU."""
    env = {**os.environ, **OTHER_MACHINE}
    probe = "import numpy, threadpoolctl; print([i.get('architecture') for i in threadpoolctl.threadpool_info()])"
    kernels = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True).stdout
    if "Nehalem" not in kernels:
        pytest.skip(f"NumPy's BLAS is not an OpenBLAS that can switch kernels (it reports {kernels.strip()})")
    selection = " or ".join(HARDEST)
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", __file__, "-k", selection],
        cwd=Path(__file__).parents[1],
        env=env,
        capture_output=True,
        text=True,
        timeout=INNER_PYTEST_SECONDS,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert f"{len(HARDEST)} passed" in out.stdout, out.stdout[-2000:]


@pytest.mark.slow(seconds=40)
def test_every_committed_run_keeps_its_policy_and_scores_what_it_stored():
    """Each committed run ships its final networks; one run per curve is re-scored on its whole evaluation set.

    On the machine that made the runs the score is the stored one to rounding; elsewhere a deterministic policy
    still follows nearly the same paths (no learning amplifies the rounding), so a few points of tolerance.
    """
    from twolink_edu.evaluation import evaluate

    for figure in dict.fromkeys(figure_of(p) for p in RUNS):  # the shipped ones and any being made
        for curve, stored in experiments.stored_runs(figure).items():
            agents = [run.agent() for run in stored]  # a missing or damaged weights file fails here
            run, agent = stored[0], agents[0]
            kept = run.meta["evaluation"]
            result = evaluate(agent.act, run.env, episodes=kept["episodes"])
            rel, points = (1e-6, 0.0) if run.trained_here else (0.02, 0.03)
            assert result.mean_return == pytest.approx(kept["mean_return"], rel=rel), f"{figure} {curve}"
            assert abs(result.success_rate - kept["success_rate"]) <= points, f"{figure} {curve}"


@pytest.mark.slow(seconds=45)
def test_the_readme_results_are_the_committed_runs():
    """The README's table and verdicts are what `python -m twolink_edu.book.report` prints from the committed runs
    (the command run as the README gives it)."""
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    block = re.search(r"<!-- results: begin -->\n(.*?)\n<!-- results: end -->", readme, flags=re.S)
    assert block, "the README lacks its results block (<!-- results: begin --> ... <!-- results: end -->)"
    assert "`python -m twolink_edu.book.report`" in readme
    printed = subprocess.run([sys.executable, "-m", "twolink_edu.book.report"], capture_output=True, text=True,
                             check=True, timeout=300).stdout  # fmt: skip
    assert block.group(1).strip() == printed.strip(), (
        "the README's results differ from the committed runs: paste the output of `python -m twolink_edu.book.report`"
    )
    for figure in ("ablation", "sound", "mismatch"):  # a curve not yet finished is named as such, and only then
        done = experiments.complete(figure)
        for curve in experiments.EXPERIMENTS[figure]:
            assert (curve in done) != (f"{figure} {curve!r}" in block.group(1)), (figure, curve)


@pytest.mark.slow(seconds=45)
def test_the_readme_prose_under_the_results_is_what_the_committed_runs_measure():
    """The paragraphs after the README's results block quote the committed runs: each number is recomputed here."""
    from twolink_edu import timing
    from twolink_edu.book.robustness import mismatch_results, sound_summaries
    from twolink_edu.book.verdicts import ACTION, PAPER_FIGURES, PARAM, Context, controlled_seconds, crossing, summarise
    from twolink_edu.control import IKController
    from twolink_edu.evaluation import evaluate

    readme = " ".join((Path(__file__).parents[1] / "README.md").read_text().split())  # prose wraps anywhere
    runs = {f"{f}/{c}": rs for f in PAPER_FIGURES for c, rs in experiments.stored_runs(f).items()}
    s = {name: summarise(rs) for name, rs in runs.items()}

    def rate(name: str, episode: int) -> np.ndarray:  # each seed's 100-episode success rate at ``episode``
        return np.array([r.history["success"][episode - 100 : episode].mean() for r in runs[name]])

    def loophole(name: str) -> tuple[str, str]:  # the share of episodes returning > 60, and of those that succeed
        ret, won = (np.concatenate([r.history[f] for r in runs[name]]) for f in ("return", "success"))
        return f"{100 * (ret > 60).mean():.0f} %", f"{100 * won[ret > 60].mean():.0f} %"

    sigma = [r.history["sigma"] for r in runs[PARAM]]
    steps = {name: [r.history["steps"][-1] / 1000 for r in runs[name]] for name in (ACTION, PARAM)}
    length = {name: np.mean([r.history["length"].mean() for r in runs[name]]) for name in (ACTION, PARAM)}
    minutes = {name: [r.wall_time_s / 60 for r in runs[name]] for name in (ACTION, PARAM)}
    assert all(rate(ACTION, 400) == 1.0)  # "100 % ... by episode 400 in every seed"
    names = list(s)
    assert names[int(np.argmin([s[k].to_90.median()[0] for k in names]))] == ACTION  # "fastest of all five curves"
    dppo_return_highest = max(("fig6/DDPG", "fig6/A3C", "fig6/DPPO"), key=lambda k: s[k].final_train_return)
    dppo_succeeds_least = min(("fig6/DDPG", "fig6/A3C", "fig6/DPPO"), key=lambda k: s[k].final_train_success)
    assert dppo_return_highest == dppo_succeeds_least == "fig6/DPPO"
    ik = evaluate(IKController(), experiments.ENV_ID, episodes=100)
    assert 80 <= s[PARAM].return_curve[-1] <= 85 and abs(s[ACTION].return_curve[-1] - ik.mean_return) < 2
    assert all(0.15 <= x.max() <= 0.25 for x in sigma)  # "rises from 0.10 to about 0.2"
    ablations = experiments.complete("ablation")
    small, no_ln = ([r.history["sigma"][-1] for r in ablations[c]] for c in ("Fig6-sized networks", "no LayerNorm"))
    assert not any(ablations[c][0].meta["config"]["layer_norm"] for c in ("Fig6-sized networks", "no LayerNorm"))
    assert max(no_ln) < min(x[-1] for x in sigma)  # "Without LayerNorm σ falls further"
    sound = sound_summaries(experiments.stored_runs("sound"))
    assert np.isnan(crossing(sound, PARAM, ACTION))  # "its return curve ends below action noise's"
    assert sound[PARAM].reached_90 == 0
    arms = {a.arm: a for a in mismatch_results(experiments.complete("mismatch"))}  # "over four arms"
    assert len(arms) == 4 and sum(name.startswith("links") for name in arms) == 2
    links = [a for name, a in arms.items() if name.startswith("links")]
    for a in links:  # DDPG beats the IK controller where the links differ, not the task-space one
        assert (a.state("IK controller"), a.state("task-space controller")) == ("holds", "does not hold"), a.arm
        assert a.control["task-space controller"].success_rate == 1.0 == 1 - a.control["IK controller"].success_rate
    physics, late = arms["physics with gravity and weak motors"], arms["commands 3 steps late"]
    assert all(c.success_rate == 1.0 for c in physics.control.values()) and np.mean(physics.ddpg_success) < 1.0
    assert max(late.ddpg_success) == 0.0 and all(c.success_rate == 1.0 for c in late.control.values())  # tuned
    assert all(t.sweep[t.default].success_rate == 0.0 for t in late.tuning.values())  # "default gains fail there too"
    from twolink_edu.book import wallclock

    sensitivity = wallclock.read()
    (holds, _, fails) = sensitivity["turns"]["success"]["fig6/DDPG"]
    xeon = next(m for m in sensitivity["measurements"] if m["cpu"].startswith("Intel"))
    assert (holds[2], fails[2]) == ("holds", "does not hold")
    assert xeon["verdicts"] == {"return": "holds", "success": "inconclusive"}  # "on that machine too"
    record = timing.read()
    cost = {c: 1e6 * timing.per_step(record, c) for c in timing.CURVES}
    ctx = Context({}, record)

    def seconds(key: str, steps: str) -> float:  # the median seed's controlled seconds to a level
        return controlled_seconds(s, ctx, key, steps, "wall_s").median()[0]

    to_return = {k: seconds(f"fig6/{k}", "steps_to_return") for k in timing.CURVES}
    to_90 = {k: seconds(f"fig6/{k}", "steps_to_90") for k in ("DDPG", "A3C")}
    core = controlled_seconds(s, ctx, "fig6/A3C", "steps_to_90", "core_s").median()[0]
    assert 1.8 < core / to_90["A3C"] < 2.2  # "about twice its wall seconds in core-seconds"
    ddpg_curve = s["fig6/DDPG"].return_curve
    peak = int(np.argmax(ddpg_curve[99:200])) + 100
    quoted = [
        f"step (DDPG {cost['DDPG']:.0f} µs, A3C {cost['A3C']:.0f} µs with its two worker processes, DPPO "
        f"{cost['DPPO']:.0f} µs)",
        f"(median {to_return['A3C']:.0f} s, against DDPG's {to_return['DDPG']:.0f} s and DPPO's "
        f"{to_return['DPPO']:.0f} s)",
        f"(median {to_90['A3C']:.0f} s against {to_90['DDPG']:.0f} s, the seeds overlapping)",
        f"parameter noise takes a median of {s[PARAM].to_return.median()[0]:.0f} episodes, action noise "
        f"{s[ACTION].to_return.median()[0]:.0f}",
        f"peaks at {ddpg_curve[peak - 1]:.1f} at episode {peak}, where the paper",
        f"and ends at {s['fig6/DDPG'].final_train_return:.1f}",
        f"passes action noise's for good near episode {crossing(s, PARAM, ACTION):.0f}",
        f"settles near the IK controller's {ik.mean_return:.0f}",
        "100 % training success (100-episode rate) by episode 400 in every seed",
        f"Parameter noise is at {100 * rate(PARAM, 400).min():.0f}–{100 * rate(PARAM, 400).max():.0f} % then",
        f"its seed mean is {100 * rate(PARAM, 1000).mean():.0f} % at episode 1000 "
        f"and {100 * rate(PARAM, 2000).mean():.0f} % at 2000",
        f"then falls to {min(x[-1] for x in sigma):.3f}–{max(x[-1] for x in sigma):.3f} in every seed",
        f"it ends at {min(no_ln):.4f}–{max(no_ln):.4f} with Fig. 7's networks otherwise unchanged",
        f"the Fig. 6-sized networks of the ablations σ ends at {min(small):.3f}–{max(small):.3f}",
        f"without it, {100 * summarise(ablations['no LayerNorm']).eval_success:.0f} % evaluation success against "
        f"{100 * s[PARAM].eval_success:.0f} %",
        f"Parameter noise's final training return, {s[PARAM].final_train_return:.1f}, is above the paper's",
        f"it comes with {100 * s[PARAM].final_train_success:.0f} % success",
        "{} of its episodes return more than 60, and only {} of those succeed".format(*loophole("fig6/DPPO")),
        "For parameter noise the figures are {} and {}".format(*loophole(PARAM)),
        f"action noise {np.mean(minutes[ACTION]):.0f} min (about {np.mean(steps[ACTION]):.0f}k env steps)",
        f"parameter noise {min(minutes[PARAM]):.0f}–{max(minutes[PARAM]):.0f} min "
        f"({min(steps[PARAM]):.0f}k–{max(steps[PARAM]):.0f}k steps",
        f"its episodes average {length[PARAM]:.0f} steps against {length[ACTION]:.0f}",
        "({:.0f} % and {:.0f} % against 0 %)".format(*(100 * np.mean(a.ddpg_success) for a in links)),
        f"both controllers succeed every time and DDPG does not quite ({100 * np.mean(physics.ddpg_success):.0f} %)",
        f"(IK controller {late.tuning['IK controller'].gain:g}, task-space controller "
        f"{late.tuning['task-space controller'].gain:g})",
        f"below {holds[1]:.2f}× the timing's ratio, and does not hold above {fails[0]:.2f}×",
        f"A3C {xeon['cost_us']['A3C']:.0f} µs and DDPG {xeon['cost_us']['DDPG']:.0f} µs per step, "
        f"{xeon['factors']['fig6/DDPG']:.2f}× the timing's ratio",
    ]
    missing = [q for q in quoted if q not in readme]
    assert not missing, f"the README's prose no longer matches the committed runs: {missing}"


@pytest.mark.slow(seconds=30)
def test_the_spatial_report_judges_each_claim_whose_3d_curves_are_committed():
    """`python -m twolink_edu.book.report --spatial` (chapter 11's numbers): every finished 3-D curve in its table, and
    a verdict in one of the four states for each claim whose curves are finished, "not measured" for the others; the
    README's spatial results are its output."""
    from twolink_edu.book.verdicts import CLAIMS
    from twolink_edu.stats import STATES

    printed = subprocess.run([sys.executable, "-m", "twolink_edu.book.report", "--spatial"], capture_output=True,
                             text=True, check=True, timeout=300).stdout  # fmt: skip
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    block = re.search(r"<!-- spatial results: begin -->\n(.*?)\n<!-- spatial results: end -->", readme, flags=re.S)
    assert block and block.group(1).strip() == printed.strip(), (
        "the README's spatial results differ from the committed runs: paste the output of "
        "`python -m twolink_edu.book.report --spatial` between its markers"
    )
    finished = {f"{f[:4]}/{c}" for f in ("fig6_3d", "fig7_3d") for c in experiments.complete(f)}
    for curve in finished:
        assert f"| {curve} (3-D) | 5 |" in printed, curve
    for claim in CLAIMS:
        line = next(line for line in printed.splitlines() if line.startswith(f"- {claim.text} -> "))
        states = re.findall(r"reading \*\*([^*]+)\*\*", line)
        if set(claim.needs) <= finished:
            assert all(s in (*STATES, "-") for s in states), line
        else:
            assert all(s in ("not measured", "-") for s in states), line


def test_the_report_refuses_an_option_it_does_not_know(capsys):
    from twolink_edu.book import report

    with pytest.raises(SystemExit) as stop:
        report.main(["--spatail"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "unrecognized arguments: --spatail" in err and "Traceback" not in err


@pytest.mark.slow(seconds=20)
def test_chapter_11s_reading_of_the_spatial_runs_is_what_they_measure():
    """Chapter 11's summary and its look at A3C speak of the committed 3-D runs: no learner comes near the
    controllers' evaluation success; DDPG with action noise (both set-ups) and DPPO learn part of the task on every
    seed; A3C and parameter noise learn nothing, A3C's policy pinned at the bound with a return near a motionless
    arm's."""
    from twolink_edu.book.verdicts import control_results
    from twolink_edu.envs import REACH_3D_ID
    from twolink_edu.evaluation import evaluate

    runs = {f"{f}/{c}": found for f in ("fig6_3d", "fig7_3d") for c, found in experiments.complete(f).items()}
    assert len(runs) == 5, sorted(runs)
    success = {name: [r.meta["evaluation"]["success_rate"] for r in found] for name, found in runs.items()}
    ceiling = min(c.success_rate for c in control_results(REACH_3D_ID, 100).values())
    assert ceiling == 1.0
    for name, values in success.items():
        assert np.mean(values) < 0.75 * ceiling, name  # none comes near the controllers
    for name in ("fig6_3d/DDPG", "fig7_3d/action noise", "fig6_3d/DPPO"):
        assert min(success[name]) >= 0.15, (name, success[name])  # part of the task, on every seed
    for name in ("fig6_3d/A3C", "fig7_3d/parameter noise"):
        assert max(success[name]) <= 0.02, (name, success[name])  # nothing
    still = evaluate(lambda obs: np.zeros(3), REACH_3D_ID, episodes=100).mean_return
    for run in runs["fig6_3d/A3C"]:
        agent, rates = run.agent(), []

        def act(obs, agent=agent, rates=rates):
            rates.append(agent.act(obs))
            return rates[-1]

        evaluate(act, REACH_3D_ID, episodes=3)
        assert np.mean(np.abs(np.reshape(rates, (-1, 3))) > 0.99) > 0.95, run.meta["seed"]  # pinned at the bound
        assert abs(run.meta["evaluation"]["mean_return"] - still) < 0.1 * abs(still), run.meta["seed"]


@pytest.mark.slow(seconds=20)
def test_chapter_11s_reading_of_speed_and_stability_on_curves_that_never_rose_is_what_the_verdicts_say():
    """Chapter 11 (§11.7) and chapter 10 (§10.1): on the spatial arm A3C's return and success never rose, and parameter
    noise's success never did, so the speed and stability readings resting on them are not applicable (both readings
    of "A3C trains fastest" and "DDPG is the most stable", the task's reading of parameter noise's speed), while
    "A3C converges less well than DDPG", a level, holds under both; on the planar arm every curve rose."""
    from twolink_edu import timing
    from twolink_edu.book.verdicts import ACTION, PARAM, Context, paper_summaries, verdicts
    from twolink_edu.stats import NO_LEARNING

    spatial, planar = paper_summaries(arm="_3d"), paper_summaries()
    never = {(k, f) for k, s in spatial.items() for f in ("return", "success") if s.never_rose(f)}
    assert never == {("fig6/A3C", "return"), ("fig6/A3C", "success"), (PARAM, "success")}, never
    assert not any(s.never_rose(f) for s in planar.values() for f in ("return", "success"))
    found = {(v.claim.text, v.reading): v.verdict for v in verdicts(spatial, Context({}, timing.read()))}
    for claim in ("A3C trains fastest in wall-clock time.", "DDPG is the most stable of the three."):
        assert found[claim, "return"] == found[claim, "success"] == NO_LEARNING, claim
    speed = f"After about 400 episodes, {PARAM.split('/')[1]} converges much faster than {ACTION.split('/')[1]}."
    assert found[speed, "success"] == NO_LEARNING and found[speed, "return"] != NO_LEARNING
    level = "A3C converges less well than DDPG."
    assert found[level, "return"] == found[level, "success"] == "holds"


def test_chapter_11s_reading_of_the_reacher_comparison_is_what_it_measured():
    """Chapter 11's reading of the committed Reacher-v5 comparison: our DDPG with Stable-Baselines3's settings
    overlaps SB3's DDPG and TD3; with Fig. 6 settings our DDPG and DPPO beat a motionless arm on every seed but lie
    wholly below SB3's intervals; A3C is worse than the motionless arm on most seeds and spreads the widest."""
    from twolink_edu import reacher
    from twolink_edu.evaluation import evaluate
    from twolink_edu.stats import t_interval

    record = reacher.read()
    assert record["complete"] and len(record["runs"]) == len(reacher.CONTENDERS) * len(reacher.SEEDS)
    values = {name: [r["eval_return"] for r in record["runs"] if r["learner"] == name] for name in reacher.CONTENDERS}
    ci = {name: t_interval(v, bounds=reacher.RETURNS) for name, v in values.items()}
    still = evaluate(lambda obs: np.zeros(2), reacher.ENV_ID, episodes=record["eval_episodes"]).mean_return

    def overlap(a: str, b: str) -> bool:
        return ci[a][1] <= ci[b][2] and ci[b][1] <= ci[a][2]

    ours, theirs = "ours: DDPG, SB3's settings", ("SB3 DDPG", "SB3 TD3")
    assert all(overlap(ours, name) for name in theirs), ci
    for name in ("ours: DDPG, Fig. 6 settings", "ours: DPPO, Fig. 6 settings"):
        assert min(values[name]) > still, (name, values[name], still)  # better than doing nothing, every seed
        assert ci[name][2] < min(ci[t][1] for t in theirs), (name, ci)  # wholly below SB3's intervals
    a3c = values["ours: A3C, Fig. 6 settings"]
    assert sum(v < still for v in a3c) > len(a3c) / 2, (a3c, still)  # most seeds: worse than the still arm
    assert np.std(a3c) == max(np.std(v) for v in values.values())
