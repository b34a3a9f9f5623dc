"""The committed full-scale runs inside the chapters (05-10): their curves, what they reached, their trained arms.

Quick mode trains only for a few episodes, too few to learn anything; these are how a chapter
shows, in either mode, what its learner does at the paper's scale -- read from the runs that ship
with the package (5 seeds x 2000 episodes each), never trained here:

* :func:`committed` -- the stored runs of one curve; :func:`best`, the one whose policy scored best;
* :func:`curves` -- their seed mean and 95% band (return and success), with the IK ceiling;
* :func:`report` -- what they reached, as printed lines;
* :func:`watch` -- an animation of one evaluation episode of a policy (a trained agent's ``act``);
* :func:`speed_up` -- a ratio of two wall times measured in the chapter, and what it means.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
from matplotlib.figure import Figure

from twolink_edu import config
from twolink_edu.envs import REACH_ID
from twolink_edu.evaluation import EvalResult
from twolink_edu.runs import StoredRun


def committed(figure: str, curve: str) -> list[StoredRun]:
    """The committed runs of one curve, seeds in order (``committed("fig6", "DDPG")[0].agent()`` is seed 0's agent)."""
    from twolink_edu.experiments import stored_runs

    runs = stored_runs(figure)
    if curve not in runs:
        raise ValueError(f"no committed runs of {figure} / {curve!r}; committed curves: {list(runs)}")
    return runs[curve]


def best(figure: str, curve: str) -> StoredRun:
    """The committed run of one curve whose final policy succeeded most on the evaluation set (lowest seed on ties)."""
    return max(committed(figure, curve), key=lambda r: (r.meta["evaluation"]["success_rate"], -r.meta["seed"]))


def curves(figure: str, curve: str, ik: EvalResult | None = None, window: int = 100) -> Figure:
    """The committed runs of one curve: the seed mean of the ``window``-episode moving mean, with its 95% band.

    ``ik``: the IK controller's evaluation, drawn as the ceiling on both panels.
    """
    from twolink_edu.plots import band_curves

    runs = committed(figure, curve)
    title = (
        f"{curve}: the committed runs ({len(runs)} seeds x {runs[0].meta['episodes']} episodes)\n"
        f"line: mean over the seeds of the {window}-episode moving mean; band: 95% t-interval of that mean"
    )
    ceilings = {} if ik is None else {"ceiling": ik.mean_return, "ceiling_success": 100 * ik.success_rate}
    return band_curves({curve: [r.history for r in runs]}, window=window, title=title, **ceilings)


def report(figure: str, curve: str) -> str:
    """What the committed runs of one curve reached: episodes to 90% success per seed, the final policies' scores."""
    from twolink_edu.curves import episodes_to_success

    runs = committed(figure, curve)
    to90 = [episodes_to_success(r.history) for r in runs]
    median = float(np.median([e if np.isfinite(e) else np.inf for e in to90]))  # a seed that never got there: last
    first = ", ".join("never" if not np.isfinite(e) else f"{e:.0f}" for e in to90)
    ev = [r.meta["evaluation"] for r in runs]
    per_seed = ", ".join(f"{100 * e['success_rate']:.0f}%" for e in ev)
    train_success = 100 * np.mean([r.history["success"][-100:].mean() for r in runs])
    lines = [
        f"{curve}, committed runs: {len(runs)} seeds x {runs[0].meta['episodes']} episodes, "
        f"{np.mean([r.wall_time_s for r in runs]):.0f} s of training per seed on the machine that made them",
        f"  first episode with 90% success over the last 100, per seed: {first} "
        + (f"(median {median:.0f})" if np.isfinite(median) else "(median: never, most seeds did not get there)"),
        f"  success over the last 100 training episodes: {train_success:.0f}% (with exploration noise)",
        f"  final policy on the evaluation set ({ev[0]['episodes']} episodes): success "
        f"{100 * np.mean([e['success_rate'] for e in ev]):.0f}%, return {np.mean([e['mean_return'] for e in ev]):.1f} "
        f"(mean over seeds; per seed {per_seed})",
    ]
    return "\n".join(lines)


def watch(policy: Callable[[np.ndarray], np.ndarray], seed: int = 10_000, env: str = REACH_ID, every: int = 1) -> str:
    """One evaluation episode of ``policy`` (seed ``seed``) as an HTML animation of every ``every``-th step.

    The title line says how the episode ended, and a caption below says what to watch, so that a reader knows
    what they are looking at.
    """
    import gymnasium as gym

    from twolink_edu.drawing import animate_episode
    from twolink_edu.evaluation import rollout

    made = gym.make(env)
    episode = rollout(made, policy, seed=seed)
    ending = f"reached and held the target in {episode.length} steps" if episode.success else "did not succeed"
    title = f"evaluation episode {seed}, return {episode.ret:.1f}:\n{ending}"  # two lines: it fits the frame
    anim = animate_episode(
        episode.q, episode.target, made.unwrapped.task, rewards=episode.rewards, every=every, title=title,
        figsize=(3.6, 3.6),
    )  # fmt: skip
    caption = (
        "<p><em>Press play. The target is orange while the tip is outside it and green while inside; success is "
        f"{config.HOLD_STEPS} steps inside in a row. Watch whether the arm swings straight to the target or "
        "searches, and whether it stops there or drifts out and back.</em></p>"
    )
    return anim.to_jshtml() + caption


def speed_up(
    what: str, base: tuple[str, float], other: tuple[str, float], load_before: float | None = None, processes: int = 2
) -> str:
    """Two timed runs as a sentence, each time named by its run: ``base = (name, seconds)`` and ``other``, and how many
    times as fast ``other`` was.  It states what was measured and no cause it did not measure -- except one it can
    see: ``load_before``, the machine's load average just before the parallel run, says whether other work was
    already using the cores its ``processes`` worker processes needed (a book built two chapters at a time is such
    work); then the ratio says what this machine gave at that moment, not what the parallelism can give.

    Chapters 06 and 07 time one process against worker processes with it.
    """
    (a, t_a), (b, t_b) = base, other
    ratio = t_a / t_b
    verdict = f"{b} {ratio:.2f}x as fast as {a}" + (" (slower, on this machine now)" if ratio < 1 else "")
    line = f"{what}: {a} {t_a:.1f} s, {b} {t_b:.1f} s; {verdict}"
    cores = os.cpu_count() or 1
    if load_before is not None and load_before > cores - processes + 0.5:
        line += (
            f"\n  but the machine was busy before the parallel run (load average {load_before:.1f} on {cores} cores): "
            f"its {processes} worker processes did not each have a core to themselves, so this ratio is not what "
            "their parallelism gives; run the cell on an idle machine to see that"
        )
    return line
