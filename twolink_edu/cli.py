"""The command line: ``twolink-edu reproduce|evaluate|grade|exercises`` (also ``python -m twolink_edu``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from twolink_edu import config


def _reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm.auto import tqdm

    from twolink_edu import experiments
    from twolink_edu.figures import EXPERIMENT_FIGURES, FIGURES, save_figure

    names = [*FIGURES, *EXPERIMENT_FIGURES] if "all" in args.what else list(dict.fromkeys(args.what))
    seeds, episodes = (2, 20) if args.quick else (args.seeds, args.episodes)
    results = Path(args.results) if args.results else (Path(args.out) / "quick-results" if args.quick else None)
    trained = [n for n in names if n in EXPERIMENT_FIGURES]
    if trained:
        experiments.reproduce(
            trained,
            seeds=seeds,
            episodes=episodes,
            out_dir=results or experiments.RESULTS_DIR,
            resume=args.resume or args.quick,
            jobs=args.jobs,
            progress=args.progress,
            eval_episodes=10 if args.quick else 100,
        )
    for name in tqdm(names, desc="figures", unit="fig", disable=not args.progress):
        fig = EXPERIMENT_FIGURES[name](results_dir=results) if name in EXPERIMENT_FIGURES else FIGURES[name]()
        for path in save_figure(fig, name, args.out):
            print(path)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import twolink_edu  # noqa: F401  (registers the environments)
    from twolink_edu.control import IKController
    from twolink_edu.evaluation import RandomPolicy, evaluate

    env = gym.make(args.env)
    policy = IKController(env.unwrapped.task) if args.policy == "ik" else RandomPolicy(env.action_space, seed=0)
    result = evaluate(policy, env, episodes=args.episodes, seed=args.seed)
    print(f"{args.policy:6s} on {args.env}: {result.summary()}")
    return 0


def _grade(args: argparse.Namespace) -> int:
    from twolink_edu.grading.grade import grade

    report = grade(args.notebook, tests_dir=args.tests, cell_timeout=args.cell_timeout, timeout=args.timeout)
    print(report.text(verbose=not args.quiet))
    return 0


def _exercises(args: argparse.Namespace) -> int:
    from twolink_edu.grading import assign

    if args.check:
        problems = assign.stale()
        for p in problems:
            print(p)
        if problems:
            print("exercises/ is stale: run `twolink-edu exercises` and commit the result", file=sys.stderr)
            return 1
        print("exercises/ is up to date with solutions/")
        return 0
    for path in assign.build(force=args.force):
        print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from twolink_edu.figures import EXPERIMENT_FIGURES, FIGURES

    parser = argparse.ArgumentParser(prog="twolink-edu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser(
        "reproduce",
        help="train what the figures need (Figs. 6, 7), store the runs, and draw every figure (PNG and PDF)",
    )
    rep.add_argument(
        "what",
        nargs="*",
        default=["all"],
        choices=["all", *FIGURES, *EXPERIMENT_FIGURES],
        metavar="FIG",
        help=f"figures to draw (default: all): {', '.join([*FIGURES, *EXPERIMENT_FIGURES])}",
    )
    rep.add_argument("--out", default="figures", help="output folder for the figures (default: figures/)")
    rep.add_argument("--seeds", type=int, default=5, help="seeds per curve for Figs. 6 and 7 (default 5)")
    rep.add_argument("--episodes", type=int, default=2000, help="episodes per run (default 2000, the paper's)")
    rep.add_argument("--results", help="folder of the stored runs (default: book/results/)")
    rep.add_argument("--resume", action="store_true", help="keep finished runs and continue interrupted ones")
    rep.add_argument("--jobs", type=int, default=1, help="runs in parallel processes (default 1)")
    rep.add_argument(
        "--quick",
        action="store_true",
        help="2 seeds x 20 episodes, stored under <out>/quick-results (as TWOLINK_EDU_QUICK=1)",
    )
    rep.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")
    rep.set_defaults(func=_reproduce)

    ev = sub.add_parser("evaluate", help="a baseline policy on the fixed evaluation set")
    ev.add_argument("--policy", choices=["ik", "random"], default="ik", help="IK controller or random actions")
    ev.add_argument("--env", default="twolink_edu/Reach-v0", help="Gymnasium id (default: twolink_edu/Reach-v0)")
    ev.add_argument("--episodes", type=int, default=config.EVAL_EPISODES, help="evaluation episodes")
    ev.add_argument("--seed", type=int, default=config.EVAL_SEED, help="seed of the first evaluation episode")
    ev.set_defaults(func=_evaluate)

    gr = sub.add_parser("grade", help="grade one exercise notebook (otter-grader), question by question")
    gr.add_argument("notebook", help="the exercise notebook, e.g. exercises/05_ddpg/05_ddpg.ipynb")
    gr.add_argument("--tests", help="folder of the tests (default: the exercise's tests in exercises/)")
    gr.add_argument("--cell-timeout", type=float, default=60.0, help="seconds per cell (default 60)")
    gr.add_argument("--timeout", type=float, default=600.0, help="seconds for the whole grading (default 600)")
    gr.add_argument("--quiet", action="store_true", help="scores only, without the reasons tests failed")
    gr.set_defaults(func=_grade)

    ex = sub.add_parser("exercises", help="make exercises/ from the masters in solutions/ (otter assign)")
    ex.add_argument("--check", action="store_true", help="only check that exercises/ is up to date")
    ex.add_argument("--force", action="store_true", help="overwrite exercise notebooks that have been run")
    ex.set_defaults(func=_exercises)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "quick", False):
        config.QUICK = True
    try:
        return args.func(args)
    except (ValueError, OSError) as err:
        print(f"twolink-edu: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
