"""The command line: ``twolink-edu reproduce`` and ``twolink-edu evaluate`` (also ``python -m twolink_edu``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from twolink_edu import config


def _reproduce(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from twolink_edu.figures import FIGURES, save_figure

    names = list(FIGURES) if "all" in args.what else args.what
    for name in tqdm(names, desc="figures", unit="fig", disable=not args.progress):
        for path in save_figure(FIGURES[name](), name, args.out):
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


def build_parser() -> argparse.ArgumentParser:
    from twolink_edu.figures import FIGURES

    parser = argparse.ArgumentParser(prog="twolink-edu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="draw the paper's figures into a folder (PNG and PDF)")
    rep.add_argument(
        "what", nargs="*", default=["all"], choices=["all", *FIGURES], help="figures to draw (default: all)"
    )
    rep.add_argument("--out", default="figures", help="output folder (default: figures/)")
    rep.add_argument("--quick", action="store_true", help="small budgets (as TWOLINK_EDU_QUICK=1)")
    rep.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    rep.set_defaults(func=_reproduce)

    ev = sub.add_parser("evaluate", help="a baseline policy on the fixed evaluation set")
    ev.add_argument("--policy", choices=["ik", "random"], default="ik", help="IK controller or random actions")
    ev.add_argument("--env", default="twolink_edu/Reach-v0", help="Gymnasium id (default: twolink_edu/Reach-v0)")
    ev.add_argument("--episodes", type=int, default=config.EVAL_EPISODES, help="evaluation episodes")
    ev.add_argument("--seed", type=int, default=config.EVAL_SEED, help="seed of the first evaluation episode")
    ev.set_defaults(func=_evaluate)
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
