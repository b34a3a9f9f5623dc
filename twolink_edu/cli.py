"""The command line: ``twolink-edu reproduce|evaluate|grade|exercises|book build`` (also ``python -m twolink_edu``)."""

from __future__ import annotations

import argparse
import contextlib
import functools
import shlex
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from twolink_edu import __version__, config, runs
from twolink_edu.envs import ENVS, REACH_ID, all_envs
from twolink_edu.files import locked, own_folder
from twolink_edu.runs import DamagedRun, load

DESCRIPTION = """\
The two-link arm of the book, its learners and its figures, from the command line.

  twolink-edu reproduce                   the paper's figures, Figs. 6 and 7 from the runs shipped with the package
  twolink-edu reproduce fig6_3d fig7_3d   Figs. 6 and 7 on the spatial arm (chapter 11), from its shipped runs
  twolink-edu reproduce --quick           the whole pipeline on small budgets (trains 2 seeds x 20 episodes)
  twolink-edu reproduce fig6 fig7 --results runs --resume
                                          train the paper's runs anew into runs/ (hours), then draw
  twolink-edu evaluate --policy ik        a baseline on the fixed evaluation set
  twolink-edu evaluate --run fig6_3d_ddpg_seed0
                                          re-score a shipped run (names: fig6_ddpg_seed0, fig7_action-noise_seed0, ...)
  twolink-edu grade NOTEBOOK              grade an exercise notebook
  twolink-edu exercises --into DIR        the graded exercises into a course folder of yours (started work kept)
  twolink-edu exercises [--check]         (instructors) make exercises/ from solutions/, in a course checkout
  twolink-edu book build [--quick] [--pdf]
                                          the book as a web site, every chapter run, into site/ (--pdf: and a PDF)
"""
QUICK_SEEDS, QUICK_EPISODES, QUICK_EVAL_EPISODES = 2, 20, 10
DEFAULT_SEEDS, DEFAULT_EPISODES = config.RUN_SEEDS, config.RUN_EPISODES


def _figure_names() -> tuple[list[str], list[str]]:
    from twolink_edu.book.catalogue import DRAWN, FROM_RUNS

    return list(DRAWN), list(FROM_RUNS)


def _figure_name(value: str) -> str:
    drawn, trained = _figure_names()
    if value not in ["all", *drawn, *trained]:
        raise argparse.ArgumentTypeError(f"unknown figure {value!r}; choose from all, {', '.join(drawn + trained)}")
    return value


def _reproduce(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from twolink_edu import experiments
    from twolink_edu.book.figures import EXPERIMENT_FIGURES, FIGURES, save_figure

    what = args.what or ["all"]
    # "all": every figure, Figs. 6 and 7 among them; the further experiments of chapter 10 are drawn when named
    names = [*FIGURES, *experiments.SHIPPED] if "all" in what else list(dict.fromkeys(what))
    if args.address is not None and args.executor != "ray":
        raise ValueError("--address is the address of a Ray cluster: use it with --executor ray")
    for option, value in (("--seeds", args.seeds), ("--episodes", args.episodes), ("--jobs", args.jobs)):
        if value is not None and value < 1:
            raise ValueError(f"{option} must be >= 1, got {value}")
    if args.quick and (args.seeds, args.episodes) != (None, None):  # typed, even as the defaults
        raise ValueError(
            f"--quick sets {QUICK_SEEDS} seeds x {QUICK_EPISODES} episodes: leave out --seeds and --episodes"
        )
    seeds, episodes = (QUICK_SEEDS, QUICK_EPISODES) if args.quick else (args.seeds or DEFAULT_SEEDS,
                                                                       args.episodes or DEFAULT_EPISODES)  # fmt: skip
    out = Path(args.out or _figures_folder(names, args.quick, seeds, episodes))
    if args.results and Path(args.results).exists() and not Path(args.results).is_dir():
        raise ValueError(f"--results {args.results} is a file, not a folder: choose a folder for the runs, e.g. runs")
    own_folder(out, "figures", example="figures/mine", create=False)  # refused now, made when a figure is written
    if args.results:
        results = Path(args.results)
    elif args.quick:
        results = out / "results"
    else:
        results = None  # the runs shipped with the package, read-only
    trained = [n for n in names if n in EXPERIMENT_FIGURES]
    if trained and results is None:
        for figure in trained:
            experiments.stored_runs(figure, runs.RESULTS_DIR)  # a damaged shipped run: say which, stop
        try:
            missing = experiments.pending(trained, seeds, episodes, runs.RESULTS_DIR, resume=True)
        except DamagedRun:
            raise
        except ValueError:  # a shipped run of another budget
            raise ValueError(
                f"the runs shipped with twolink-edu are {DEFAULT_SEEDS} seeds x {DEFAULT_EPISODES} episodes, not the "
                f"{seeds} x {episodes} asked for: pass --results DIR to train those into a folder of yours"
            ) from None
        if missing:
            figure, curve, seed = missing[0]
            raise ValueError(
                f"the runs shipped with twolink-edu do not include {len(missing)} of the runs asked for "
                f"(e.g. {figure} {curve} seed {seed} with {episodes} episodes): pass --results DIR to train "
                "them into a folder of yours (the shipped runs are read-only)"
            )
    elif trained:
        own_folder(out, "figures", example="figures/mine")  # every check passed: made now (the quick runs go in it)
        _reproduce_into(args, results, trained, seeds, episodes)
    shown = args.progress and sys.stderr.isatty()  # piped: the figures' paths alone, one a line, no bar between
    with locked(out, "--out folder"), tqdm(names, desc="figures", unit="fig", disable=not shown) as bar:
        for name in bar:
            if name in EXPERIMENT_FIGURES:
                fig = EXPERIMENT_FIGURES[name](results_dir=results or runs.RESULTS_DIR, seeds=seeds, episodes=episodes)
            else:
                fig = FIGURES[name]()
            for path in save_figure(fig, name, out):
                bar.write(str(path), file=sys.stdout)  # a line of its own, above the bar, piped or not
    return 0


def _reproduce_into(args: argparse.Namespace, results: Path, trained: list[str], seeds: int, episodes: int) -> None:
    """Train what ``trained`` lacks into ``results``; a damaged run's error suggests the command as typed, resumed."""
    from twolink_edu import experiments

    try:
        experiments.reproduce(
            trained,
            seeds=seeds,
            episodes=episodes,
            out_dir=results,
            resume=args.resume or args.quick,
            jobs=args.jobs,
            progress=args.progress,
            eval_episodes=QUICK_EVAL_EPISODES if args.quick else 100,
            executor=args.executor,
            address=args.address,
        )
    except DamagedRun as err:
        if err.path is None or err.path.parent.resolve() == runs.RESULTS_DIR.resolve():
            raise
        again = shlex.join(["twolink-edu", *args.typed, *([] if args.resume else ["--resume"])])
        raise ValueError(
            f"stored run {err.path} cannot be read: {err.reason}; train it again with `{again}`, which moves the "
            f"damaged run's files into {err.path.parent / runs.DAMAGED}/ (nothing is deleted) and trains it anew"
        ) from None


def _figures_folder(names: list[str], quick: bool, seeds: int, episodes: int) -> str:
    """Where figures go without ``--out``: runs smaller than the paper's never replace its full-scale figures."""
    from twolink_edu.book.catalogue import FROM_RUNS

    if quick:
        return "figures/quick"
    trial = any(n in FROM_RUNS for n in names) and (seeds, episodes) != (DEFAULT_SEEDS, DEFAULT_EPISODES)
    return f"figures/trial-{seeds}x{episodes}" if trial else "figures"


def _evaluate(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import twolink_edu  # noqa: F401  (registers the environments)
    from twolink_edu.control import IKController, TaskSpaceController
    from twolink_edu.envs.base import ArmEnv
    from twolink_edu.evaluation import RandomPolicy, evaluate

    if args.episodes is not None and args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    if args.run is not None and args.agent is not None:
        raise ValueError("--run and --agent each name the policy to score: give one of them")
    if args.run is not None:
        return _evaluate_run(args)
    if args.results is not None:
        raise ValueError("--results is the folder of stored runs for --run")
    if args.agent is not None:
        return _evaluate_agent(args)
    args.policy, args.env = args.policy or "ik", args.env or REACH_ID
    args.seed = config.EVAL_SEED if args.seed is None else args.seed
    if args.seed < 0:
        raise ValueError(f"--seed must be a whole number >= 0, got {args.seed}")
    ours = [e.id for e in all_envs()]
    if args.env not in ours:
        raise ValueError(f"unknown environment {args.env!r}: twolink-edu evaluates its own arms, {', '.join(ours)}")
    env = gym.make(args.env)
    if not isinstance(env.unwrapped, ArmEnv):
        raise ValueError(f"{args.env} is not one of twolink-edu's arms: choose from {', '.join(ours)}")
    task = env.unwrapped.task
    policy = {"ik": lambda: IKController(task), "taskspace": lambda: TaskSpaceController(task),
              "random": lambda: RandomPolicy(env.action_space, seed=0)}[args.policy]()  # fmt: skip
    result = evaluate(policy, env, episodes=args.episodes or config.EVAL_EPISODES, seed=args.seed)
    print(f"{args.policy:9s} on {args.env}: {result.summary()}")
    return 0


def _evaluate_agent(args: argparse.Namespace) -> int:
    """Score an agent file (``agent.save(path)``) on the evaluation set of an env (any Gymnasium id with its spaces)."""
    import gymnasium as gym

    from twolink_edu.algos import registry, saving
    from twolink_edu.evaluation import evaluate

    if args.policy is not None:
        raise ValueError("--agent scores the saved agent's own policy: leave out --policy")
    agent = registry.get(saving.learner_of(args.agent)).Agent.load(args.agent)
    env_id = args.env or REACH_ID
    if env_id not in gym.registry:
        raise ValueError(f"unknown environment {env_id!r}: give the Gymnasium id the agent was trained on")
    env = gym.make(env_id)
    shape, box = env.observation_space.shape, env.action_space
    if shape != (agent.obs_dim,) or not isinstance(box, gym.spaces.Box) or box.shape != agent.bounds.low.shape:
        raise ValueError(
            f"{args.agent} acts on {agent.obs_dim} observed values with {agent.bounds.low.size} actions; {env_id} "
            f"observes {shape} and acts with {box}: give the env it was trained on with --env ID"
        )
    seed = config.EVAL_SEED if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be a whole number >= 0, got {seed}")
    result = evaluate(agent.act, env, episodes=args.episodes or config.EVAL_EPISODES, seed=seed)
    print(f"{Path(args.agent).name} on {env_id}: {result.summary()}")
    return 0


def _evaluate_run(args: argparse.Namespace) -> int:
    """Re-score a stored run's final policy on the evaluation set, beside the evaluation stored with it."""
    from twolink_edu import experiments
    from twolink_edu.evaluation import evaluate

    typed = [option for option in ("policy", "env", "seed") if getattr(args, option) is not None]
    if typed:
        raise ValueError(
            "--run scores a stored run's own policy on its own evaluation set: leave out "
            + ", ".join(f"--{option}" for option in typed)
        )
    folder = Path(args.results) if args.results else runs.RESULTS_DIR
    if args.results and not folder.is_dir():
        raise ValueError(
            f"--results {folder} is not a folder of stored runs: give the folder a reproduce wrote them to"
        )
    path = Path(args.run) if args.run.endswith(".json") else folder / f"{args.run}.json"
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a stored run: give a run's name or the path of its .json file")
    if not path.exists() and args.run.endswith(".json"):
        raise ValueError(f"no file {path}: give the path of a stored run's .json file, or a run's name")
    if not path.exists():
        known = sorted(p.stem for p in folder.glob("*_seed*.json"))
        firsts = []  # seed 0 of a curve of each figure, the paper's first
        for figure, curves in experiments.EXPERIMENTS.items():
            firsts += [name for name in (runs.run_name(figure, c, 0) for c in curves) if name in known][:1]
        shown = (firsts or known)[:8]
        shown = ", ".join(shown) + (f", ... ({len(known)} in all)" if len(known) > len(shown) else "")
        raise ValueError(f"no stored run {args.run!r} in {folder}: give one of its runs, e.g. {shown or '(none)'}")
    stored = load(path, experiments.EXPERIMENTS)
    kept = stored.meta["evaluation"]
    episodes = args.episodes or kept["episodes"]
    result = evaluate(stored.agent().act, stored.env, episodes=episodes)
    meta = stored.meta
    print(
        f"{path.stem} ({meta['learner']}, seed {meta['seed']}, {meta['episodes']} episodes trained): {result.summary()}"
    )
    if episodes == kept["episodes"]:
        print(
            f"  stored with the run: mean return {kept['mean_return']:7.2f}   "
            f"success {100 * kept['success_rate']:5.1f}%   -> {rescore_verdict(stored, result)}"
        )
    return 0


RESCORE_RETURN_TOLERANCE, RESCORE_SUCCESS_TOLERANCE = 2.0, 0.03
"""How far a re-score on another CPU may fall from the stored one and still be rounding: a few of the 100 episodes
may end otherwise. Measured: the 25 runs of Figs. 6-7, trained on an Intel Xeon and re-scored on an AMD EPYC, differ
by at most 0.68 in mean return and 1 point in success (one episode); 20 of them by less than 1e-5."""


def rescore_verdict(stored, result) -> str:
    """Whether a re-score agrees with the stored evaluation: bit for bit on the run's own platform, within rounding
    on another (the run's stored platform fingerprint says which), or not at all."""
    kept = stored.meta["evaluation"]
    d_return = abs(result.mean_return - kept["mean_return"])
    d_success = abs(result.success_rate - kept["success_rate"])
    if stored.trained_here:
        if d_return <= 1e-9 * max(1.0, abs(kept["mean_return"])) and d_success < 1e-12:
            return "the same"
        return "DIFFERENT (the file or the code changed: this is the CPU the run was trained on)"
    trained_on = stored.meta["provenance"].get("platform", {}).get("cpu", "an unrecorded CPU")
    if d_return <= RESCORE_RETURN_TOLERANCE and d_success <= RESCORE_SUCCESS_TOLERANCE + 1e-12:
        return f"within rounding on another CPU (trained on {trained_on}; return off by {d_return:.2g})"
    return f"DIFFERENT (the file or the code changed; beyond another CPU's rounding: trained on {trained_on})"


def _grade(args: argparse.Namespace) -> int:
    import importlib.util

    from twolink_edu.grading import class_run, grade, notebook
    from twolink_edu.processes import adopt_orphans

    for path in map(Path, args.notebook):  # said at once, before the grader starts anything
        notebook.check_notebook_path(path)
    if importlib.util.find_spec("otter") is None:
        raise ValueError("grading needs otter-grader: pip install 'twolink-edu[grading]' (or the project's dev extra)")
    if args.csv is not None:
        class_run.check_csv_target(Path(args.csv))
    grade.check_limits(args.cell_timeout, args.timeout)
    # the grading process imports only from the environment: never from the folder it runs in, which a student's
    # file could be written to where there is no sandbox
    sys.path[:] = [p for p in sys.path if p not in ("", ".") and Path(p).resolve() != Path.cwd().resolve()]
    adopt_orphans()  # this process only grades: what escapes a dying student process comes back, to be stopped
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    options = {
        "tests_dir": args.tests,
        "solutions": args.solutions,
        "exercise": args.exercise,
        "cell_timeout": args.cell_timeout,
        "timeout": args.timeout,
        "seed": args.seed,
        "isolate": False if args.no_isolation else None,
    }
    if len(args.notebook) == 1 and args.csv is None:
        # graded in a process of its own: whatever the notebook does, this one prints a report
        reports = class_run.grade_in_workers([args.notebook[0]], options)
        if not reports[0].questions and reports[0].problem:  # not graded at all: one line, exit code 2
            raise ValueError(reports[0].problem)
    else:
        reports = class_run.grade_class(args.notebook, csv_path=args.csv, jobs=args.jobs, **options)
    for report in reports:
        print(report.text(verbose=not args.quiet))
    if args.csv:
        print(f"grades of {len(reports)} notebooks written to {args.csv}")
    return 0


def _exercises(args: argparse.Namespace) -> int:
    from twolink_edu.grading import assign

    if args.into is not None:
        if args.root or args.check:
            raise ValueError(
                "--into puts the exercises this installation carries into a course folder: it takes neither --root "
                "nor --check (those work on the instructor's course checkout)"
            )
        into = Path(args.into)
        written = assign.put_into(into, force=args.force)
        for path in written:
            print(path)
        n = len(written)
        done = f"wrote {n} exercise{'s' * (n != 1)} into {into}/" if n else f"the exercises in {into}/ are up to date"
        print(f"{done}: open them with `jupyter lab {shlex.quote(str(into))}`")
        return 0
    solutions, exercises = assign.course_folders(args.root)
    if args.check:
        problems = assign.stale(solutions, exercises)
        for p in problems:
            print(p)
        if problems:
            print(f"{exercises} is stale: run `twolink-edu exercises` and commit the result", file=sys.stderr)
            return 1
        print(f"{exercises} is up to date with {solutions}")
        return 0
    command = "twolink-edu exercises" + (f" --root {shlex.quote(args.root)}" if args.root else "")
    for path in assign.build(solutions, exercises, force=args.force, command=command):
        print(path)
    return 0


def _book(args: argparse.Namespace) -> int:
    import time

    from twolink_edu.book.site import build
    from twolink_edu.book.site_pdf import PDF_NAMES

    out = Path(args.out or ("site-quick" if args.quick else "site"))
    start = time.perf_counter()
    index = build(out, quick=args.quick, book_dir=args.book, exercises_dir=args.exercises, jobs=args.jobs,
                  repository=args.repository, pdf=args.pdf)  # fmt: skip
    edition = "quick edition" if args.quick else "full edition"
    print(f"the {edition} is in {out}/ ({time.perf_counter() - start:.0f} s): open {index}")
    if args.pdf:
        print(f"its print edition: {out / PDF_NAMES[args.quick]}")
    return 0


def _path(value: str) -> str:
    """A path option's value: refused if empty (an empty ``--out=`` would otherwise mean the default)."""
    if not value.strip():
        raise argparse.ArgumentTypeError("a path may not be empty: give a folder or file name")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors in the command line's one-line form (and its exit code, 2)."""

    def error(self, message: str):
        self.exit(2, f"twolink-edu: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    drawn, trained = _figure_names()
    parser = _Parser(prog="twolink-edu", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"twolink-edu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    rep = sub.add_parser(
        "reproduce",
        help="draw the figures (PNG and PDF); Figs. 6 and 7 from stored runs, training what is missing",
        description="Draw the book's figures. Figs. 6 and 7 come from stored runs: by default the full-scale runs "
        "shipped with the package; with --results DIR, the runs in DIR, training the missing ones first. The "
        "experiments of chapter 10 (ablation: parameter noise set up four other ways; sound: Figs. 6-7 on the sound "
        "reward; mismatch: DDPG on arms unlike the IK controller's model) and chapter 11's (fig6_3d, fig7_3d: Figs. "
        "6-7 on the spatial arm) are drawn when named.",
    )
    rep.add_argument(
        "what",
        nargs="*",
        type=_figure_name,
        metavar="FIG",
        help=f"figures to draw (default: all, the paper's: {', '.join([*drawn, 'fig6', 'fig7'])}); named: "
        f"{', '.join(t for t in trained if t not in ('fig6', 'fig7'))}",
    )
    rep.add_argument(
        "--out", type=_path, help="output folder for the figures (default: figures/, or figures/quick/ with --quick)"
    )
    rep.add_argument("--seeds", type=int, help=f"seeds per curve for Figs. 6 and 7 (default {DEFAULT_SEEDS})")
    rep.add_argument(
        "--episodes",
        type=int,
        help=f"episodes per run (default {DEFAULT_EPISODES}, the paper's)",
    )
    rep.add_argument(
        "--results",
        type=_path,
        help="folder of stored runs to read and train into (default: the runs shipped with the package, read-only)",
    )
    rep.add_argument(
        "--resume", action="store_true", help="keep finished runs in --results and continue interrupted ones"
    )
    rep.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="tasks at a time (default 1); each DDPG curve's seeds train as --jobs stacks, one process each",
    )
    rep.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="where the runs train: processes of this machine (default), or a Ray cluster (pip install ray)",
    )
    rep.add_argument("--address", help="with --executor ray: the cluster's address (default: a local Ray, --jobs CPUs)")
    rep.add_argument(
        "--quick",
        action="store_true",
        help=f"{QUICK_SEEDS} seeds x {QUICK_EPISODES} episodes into <out>/results, the figures marked as quick runs",
    )
    rep.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")
    rep.set_defaults(func=_reproduce)

    ev = sub.add_parser("evaluate", help="a baseline policy, or a stored run's trained policy, on the evaluation set")
    ev.add_argument("--policy", choices=["ik", "taskspace", "random"],
                    help="IK controller (default), the task-space controller, or random actions")  # fmt: skip
    ev.add_argument(
        "--run",
        metavar="NAME",
        help="a stored run's final policy instead, e.g. fig6_ddpg_seed0 (a committed run) or a .json path",
    )
    ev.add_argument("--results", type=_path, help="with --run: the folder of stored runs (default: the committed runs)")
    ev.add_argument(
        "--agent",
        type=_path,
        metavar="FILE",
        help="an agent saved with agent.save(FILE) instead, on --env",
    )
    ev.add_argument(
        "--env",
        metavar="ID",
        help=f"one of the package's arms: {', '.join(e.id for e in ENVS)} (default: {REACH_ID}); with --agent, any "
        "registered id the agent acts in",
    )
    ev.add_argument(
        "--episodes",
        type=int,
        help=f"evaluation episodes (default {config.EVAL_EPISODES}, or as many as the run was scored on)",
    )
    ev.add_argument(
        "--seed",
        type=int,
        help=f"seed of the first evaluation episode (default {config.EVAL_SEED})",
    )
    ev.set_defaults(func=_evaluate)

    gr = sub.add_parser("grade", help="grade exercise notebooks question by question (one, or a class with --csv)")
    gr.add_argument("notebook", nargs="+", help="exercise notebooks, e.g. exercises/05_ddpg/05_ddpg.ipynb")
    gr.add_argument(
        "--solutions",
        type=_path,
        help="the instructor's masters (default: ./solutions if there): their tests, hidden ones too",
    )
    gr.add_argument(
        "--tests", type=_path, help="a folder of tests to use instead (default: the masters, else ./exercises/)"
    )
    gr.add_argument("--exercise", help="grade as this exercise, e.g. 05_ddpg (default: the notebook's file name)")
    gr.add_argument(
        "--csv", type=_path, help="write one row per notebook (scores per question, reasons) to this CSV file"
    )
    gr.add_argument("--jobs", type=int, help="notebooks graded in parallel (default: one per CPU core)")
    gr.add_argument("--seed", type=int, help="the seed of the hidden tests' inputs (default: a fresh one)")
    gr.add_argument("--cell-timeout", type=float, default=60.0, help="seconds per cell (default 60)")
    gr.add_argument("--timeout", type=float, default=600.0, help="seconds for a whole notebook (default 600)")
    gr.add_argument("--quiet", action="store_true", help="scores only, without the reasons tests failed")
    gr.add_argument(
        "--no-isolation",
        action="store_true",
        help="run students' code without the operating system's sandbox (bubblewrap), where it is missing; a class "
        "run refuses to go without it unless given this",
    )
    gr.set_defaults(func=_grade)

    ex = sub.add_parser(
        "exercises",
        help="put the graded exercises into a course folder (--into DIR); instructors: make exercises/ from the "
        "masters in solutions/ (otter assign)",
    )
    ex.add_argument(
        "--into",
        type=_path,
        metavar="DIR",
        help="put the exercises this installation carries into the course folder DIR (made if new): a file there is "
        "replaced only if twolink-edu put it there and nobody changed it since; started work is refused, or kept "
        "beside with --force",
    )
    ex.add_argument(
        "--root", type=_path, help="the course checkout holding solutions/ and exercises/ (default: this folder)"
    )
    ex.add_argument("--check", action="store_true", help="only check that exercises/ is up to date")
    ex.add_argument(
        "--force",
        action="store_true",
        help="make fresh exercises where someone changed them too: each changed file is kept as NAME.mine.ipynb",
    )
    ex.set_defaults(func=_exercises)

    bk = sub.add_parser("book", help="the book as a static web site (twolink-edu book build)")
    bk_sub = bk.add_subparsers(dest="book_command", required=True, metavar="ACTION", parser_class=_Parser)
    bb = bk_sub.add_parser(
        "build",
        help="run every chapter and build the site: full scale (default) or --quick",
        description="Run every chapter (full scale, reading the committed runs; or --quick) and build a static web "
        "site of the book that loads nothing from the network.",
    )
    bb.add_argument("--quick", action="store_true", help="the chapters on their small budgets (as the tests run them)")
    bb.add_argument(
        "--out",
        type=_path,
        help="the site's folder (default: site/, or site-quick/ with --quick): a site built before is replaced "
        "whole if it holds only what that build wrote; a folder holding anything else is refused",
    )
    bb.add_argument(
        "--pdf",
        action="store_true",
        help="print the site into one PDF too, in its folder (twolink-edu.pdf, or twolink-edu-quick.pdf with --quick): "
        "Chromium's print, offline, with a contents page and page numbers",
    )
    bb.add_argument("--book", type=_path, help="the chapters' folder (default: ./book)")
    bb.add_argument("--exercises", type=_path, help="the exercises' folder the pages link (default: ./exercises)")
    bb.add_argument("--jobs", type=int, default=2, help="chapters run at a time (default 2)")
    bb.add_argument(
        "--repository",
        metavar="URL",
        help="the course's git repository, which the Take the course page links (default: the Repository or Source "
        "URL of pyproject.toml's [project.urls], if any; without one the page says to ask the instructor)",
    )
    bb.set_defaults(func=_book)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``, a cancelled job): the command ends as Ctrl-C ends it, letting go of every lock
    and temporary folder."""

    stopping = False


def _terminate(psutil: ModuleType, signum: int, frame: object) -> None:
    """SIGTERM may reach this process alone, where Ctrl-C in a terminal reaches its children too: pass it on to them
    as Ctrl-C (its pools' workers and a book build's chapters stop as they do at Ctrl-C), then stop as Ctrl-C stops.
    A second SIGTERM while the first is handled only stops."""
    if not Terminated.stopping:
        Terminated.stopping = True
        for child in psutil.Process().children():
            with contextlib.suppress(psutil.Error):
                child.send_signal(signal.SIGINT)
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)  # --version and --help end here, before anything heavy is imported
    args.typed = argv  # what was typed, for a message that suggests it again
    main_thread = threading.current_thread() is threading.main_thread()
    import psutil  # imported before SIGTERM can arrive: its handler uses it

    before = signal.signal(signal.SIGTERM, functools.partial(_terminate, psutil)) if main_thread else None
    try:
        config.check_environment()
        if getattr(args, "quick", False):
            config.QUICK = True
        return args.func(args)
    except Terminated:
        print("twolink-edu: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("twolink-edu: interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        if not isinstance(err, _user_errors()):
            raise
        message = " ".join(str(err).split()) or type(err).__name__
        print(f"twolink-edu: error: {message}", file=sys.stderr)
        return 2
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, before)


def _user_errors() -> tuple[type[BaseException], ...]:
    """The errors that are the user's to fix, reported in one line: bad input, files, a run that diverged."""
    import gymnasium as gym

    from twolink_edu.algos.common import TrainingDiverged
    from twolink_edu.algos.parallel import WorkerFailed
    from twolink_edu.book.site import BuildError
    from twolink_edu.book.site_pdf import PrintError

    return (ValueError, OSError, TrainingDiverged, WorkerFailed, BuildError, PrintError, gym.error.Error)


if __name__ == "__main__":
    raise SystemExit(main())
