"""The experiments' figures (chapters 08-10), from stored runs (the committed ones by default).

Fig. 6 and Fig. 7; the parameter-noise ablations beside Fig. 7's parameter-noise curve; the five
curves on the sound reward; and the applicability sweep with DDPG trained on each mismatched arm.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from pathlib import Path

from matplotlib.figure import Figure

from twolink_edu import config
from twolink_edu.control import IKController
from twolink_edu.evaluation import EvalResult, evaluate

PAPER_SEEDS, PAPER_EPISODES = config.RUN_SEEDS, config.RUN_EPISODES
"""The budget of the committed runs: a figure drawn from fewer seeds or episodes says so in its title."""


@functools.cache
def _ik(env: str = "twolink_edu/Reach-v0") -> EvalResult:
    """The IK controller (the nominal model, in ``env``'s space) on ``env``'s evaluation set: each panel's ceiling."""
    from twolink_edu.envs import make_env
    from twolink_edu.task import ReachTask

    return evaluate(IKController(ReachTask(dims=make_env(env).unwrapped.task.dims)), env)


def _experiment_figure(
    figure: str,
    title: str,
    results_dir: Path | None,
    x: str,
    window: int | None,
    reference: dict | None = None,
    finished: bool | Mapping = False,
    **select: int | None,
) -> Figure:
    from twolink_edu.experiments import EXPERIMENTS, complete, stored_runs
    from twolink_edu.plots import band_curves
    from twolink_edu.runs import RESULTS_DIR

    store = results_dir or RESULTS_DIR
    if finished is not False:  # only the curves with every seed at the paper's budget
        found = complete(figure, store) if finished is True else dict(finished)
        if not found:
            raise ValueError(f"no curve of {figure} is finished in {store}: train it with "
                             f"`twolink-edu reproduce {figure} --results DIR`")  # fmt: skip
    else:
        found = stored_runs(figure, store, **select)
    runs = {**(reference or {}), **found}
    n_seeds = min(len(rs) for rs in runs.values())
    n_episodes = min(r.meta["episodes"] for rs in runs.values() for r in rs)
    if n_seeds < PAPER_SEEDS or n_episodes < PAPER_EPISODES:
        title = f"SMALL RUN ({n_seeds} seed(s) x {n_episodes} episodes): not the paper's scale\n{title}"
    histories = {curve: [r.history for r in rs] for curve, rs in runs.items()}
    episodes = min(len(h) for hs in histories.values() for h in hs)
    ik = _ik(next(iter(EXPERIMENTS[figure].values())).env)  # the ceiling on the arm the curves trained on
    window = window or min(100, max(1, episodes // 5))
    title += f"\nlines: mean over the seeds of the {window}-episode moving mean; bands: 95% t-interval of that mean"
    return band_curves(
        histories, window=window, x=x, ceiling=ik.mean_return, ceiling_success=100 * ik.success_rate, title=title
    )


def figure_6(
    results_dir: Path | None = None, x: str = "episode", window: int | None = None, **select: int | None
) -> Figure:
    """Fig. 6: DDPG, A3C and DPPO, from the stored runs (seed mean and 95% t-interval band).

    ``window``: the moving mean's (default 100, the paper's; less for short runs).  ``select``:
    ``seeds=`` and ``episodes=`` of :func:`~twolink_edu.experiments.stored_runs`.
    """
    title = "Fig. 6: DDPG, A3C and DPPO on the reaching task"
    return _experiment_figure("fig6", title, results_dir, x, window, **select)


def figure_7(
    results_dir: Path | None = None, x: str = "episode", window: int | None = None, **select: int | None
) -> Figure:
    """Fig. 7: DDPG with action noise and with parameter noise, from the stored runs (as :func:`figure_6`)."""
    title = "Fig. 7: DDPG with action noise and with parameter noise"
    return _experiment_figure("fig7", title, results_dir, x, window, **select)


def figure_7_ablations(
    results_dir: Path | None = None,
    x: str = "episode",
    window: int | None = None,
    finished: bool | Mapping = False,
    **select: int | None,
) -> Figure:
    """Fig. 7's parameter noise with one choice changed at a time (the ``ablation`` runs), beside the shipped curve.

    ``finished``: ``True`` draws only the ablations with every seed at the paper's budget (otherwise whatever is
    stored); a mapping of curve to runs draws those, already read by :func:`~twolink_edu.experiments.complete`.
    """
    from twolink_edu.experiments import stored_runs

    paper = {"parameter noise (Fig. 7)": stored_runs("fig7")["parameter noise"]}  # the shipped runs
    title = "Parameter noise: the paper's set-up and four others"
    return _experiment_figure("ablation", title, results_dir, x, window, reference=paper, finished=finished, **select)


def _curves_of(figure: str, title: str, doc: str) -> Callable[..., Figure]:
    """The drawing of an experiment's stored curves (``figure``'s runs), titled ``title``: :func:`figure_sound` and
    the spatial figures are this one drawing, each of its own runs."""

    def draw(
        results_dir: Path | None = None,
        x: str = "episode",
        window: int | None = None,
        finished: bool | Mapping = False,
        **select: int | None,
    ) -> Figure:
        return _experiment_figure(figure, title, results_dir, x, window, finished=finished, **select)

    draw.__doc__ = doc
    return draw


figure_sound = _curves_of(
    "sound",
    "Figs. 6 and 7 on the sound reward (a broken hold pays back its +1s)",
    "The five curves of Figs. 6 and 7 trained on ``ReachSound-v0``, the reward without the loophole (as above).",
)
figure_6_3d = _curves_of(
    "fig6_3d",
    "Fig. 6 in three dimensions: DDPG, A3C and DPPO on the spatial arm",
    "Fig. 6's learners on the spatial arm (``fig6_3d`` runs, as :func:`figure_sound`).",
)
figure_7_3d = _curves_of(
    "fig7_3d",
    "Fig. 7 in three dimensions: action noise and parameter noise on the spatial arm",
    "Fig. 7's action and parameter noise on the spatial arm (``fig7_3d`` runs, as :func:`figure_sound`).",
)


def figure_applicability(results_dir: Path | None = None, **select: int | None) -> Figure:
    """The IK controller (nominal model) and DDPG on arms with other links; DDPG retrained on each where stored."""
    from twolink_edu.book.fig_applicability import applicability_figure, model_error_sweep, retrained_success
    from twolink_edu.experiments import stored_runs
    from twolink_edu.runs import RESULTS_DIR

    sweep = model_error_sweep(errors=(-20, -10, 0, 10, 20), seeds=5, episodes=20)
    return applicability_figure(sweep, retrained_success(stored_runs("mismatch", results_dir or RESULTS_DIR, **select)))
