"""The README's results section (and chapter 10's): every curve's table and every claim's verdict, from stored runs.

``python -m twolink_edu.book.report`` prints it; a test keeps the README's section equal to it.
``python -m twolink_edu.book.report --spatial`` prints the same for the runs on the spatial arm (chapter 11), each
curve's per-seed values and each claim's verdicts beside the planar ones.
"""

from __future__ import annotations

from typing import Any

from twolink_edu.book import wallclock
from twolink_edu.book.robustness import APPLICABILITY_CLAIM, robustness, tuning_table
from twolink_edu.book.verdicts import CLAIMS, READINGS, TABLE_HEADER, Context, control_results, paper_summaries
from twolink_edu.config import TUNING_EPISODES
from twolink_edu.runs import RESULTS_DIR


def results_markdown(results_dir: Any = None, eval_episodes: int = 100) -> str:
    """The table of every curve and the verdict of every claim, with each change, from the runs in ``results_dir``
    (the committed ones by default), the controllers on ``eval_episodes`` and the shipped controlled timing."""
    from twolink_edu import experiments, timing

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    summaries = paper_summaries(results_dir)
    ctx = Context(control_results(experiments.ENV_ID, eval_episodes), timing.read())
    lines = [TABLE_HEADER, *(s.row(name) for name, s in summaries.items())]
    lines += [
        f"| {name} (chapter 02) | — | — | — | — | {100 * c.success_rate:.0f}% | {c.mean_return:.1f} | — |"
        for name, c in ctx.control.items()
    ]
    lines += [
        "",
        "The paper's claims, each read two ways with the criteria in `twolink_edu/book/verdicts.py` (chapter 10): "
        "by the smoothed return the paper's figures plot, and by success, the verdict the book holds to. Each "
        "verdict is holds, does not hold or inconclusive (or not applicable: no learning, for speed or stability read "
        "on a curve that never rose), with the per-seed values or the interval it rests on; a dash marks a reading a "
        "claim does not have (a level of return has no success reading):",
        "",
    ]
    finished = {f: experiments.complete(f, results_dir) for f in ("ablation", "sound", "mismatch")}
    robust = robustness(summaries, ctx, results_dir, finished=finished)
    unfinished = [f"{f} {c!r}" for f, done in finished.items() for c in experiments.EXPERIMENTS[f] if c not in done]
    for claim in CLAIMS:
        by = {v.reading: v for v in robust.paper if v.claim is claim}
        parts = [
            f"{READINGS[name].split(' (')[0].removeprefix('the ')} **{v.verdict}**"
            + (f" ({v.numbers})" if v.numbers != "-" else "")
            + ("" if (turn := robust.turned_by(claim, name)) is None else f", but {turn[1]} with {turn[0]} (below)")
            for name, v in by.items()
        ]
        lines.append(f"- {claim.text} -> " + "; ".join(parts))
    found = "; ".join(f"against the {name} **{state}**" for name, state in robust.applicability.items())
    lines.append(f"- {APPLICABILITY_CLAIM} -> {found or 'not measured'} (the model-mismatch arms, below)")
    lines += ["", f"The wall-clock claim on each CPU whose costs per env step were measured ({wallclock.SHIPPED}):", ""]
    lines += [f"- {line}" for line in wallclock.lines(wallclock.read())]
    lines += [
        "",
        "Each claim judged again with one set-up changed (chapter 10, §10.5), from the finished curves of the "
        "`ablation`, `sound` and `mismatch` experiments (five seeds × 2000 episodes each). The ablation column is "
        "OpenAI Baselines' set-up of parameter noise, and the lines under the table give every ablation; the sound "
        "reward does not judge the level of return only the loophole pays (a dash):",
        "",
        robust.markdown(),
        "",
        *(f"- {line}" for line in robust.numbers()),
        *(f"- **{line}**" for line in robust.changes()),
        *([f"- not finished yet, so not judged: {', '.join(unfinished)}"] if unfinished else []),
    ]
    if table := tuning_table(robust.arms):
        lines += ["", "Each controller's gain on each mismatched arm, swept on a tuning set apart from the evaluation "
                  f"set ({TUNING_EPISODES} episodes per gain; success / mean return; the chosen gain in bold):", "",
                  table]  # fmt: skip
    return "\n".join(lines).rstrip()


def spatial_markdown(results_dir: Any = None, eval_episodes: int = 100) -> str:
    """Figs. 6 and 7's curves on the spatial arm (chapter 11) from the runs in ``results_dir`` (the committed ones by
    default): the table, each seed's values, and every claim's verdicts in 3-D beside the planar ones."""
    from twolink_edu import timing
    from twolink_edu.book.verdicts import verdicts
    from twolink_edu.envs import REACH_3D_ID, REACH_ID

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    spatial, planar = paper_summaries(results_dir, arm="_3d"), paper_summaries()
    control = control_results(REACH_3D_ID, eval_episodes)
    try:
        record_3d = timing.read(figure="fig6_3d")
    except ValueError:
        record_3d = timing.read()  # the planar costs per env step stand in
    lines = [TABLE_HEADER, *(s.row(f"{name} (3-D)") for name, s in spatial.items())]
    lines += [f"| {name} on the spatial arm | — | — | — | — | {100 * c.success_rate:.0f}% | {c.mean_return:.1f} | — |"
              for name, c in control.items()]  # fmt: skip
    lines += ["", "Per seed (seeds 0-4):", ""]
    for name, s in spatial.items():
        lines.append(
            f"- {name}: episodes to 90% success {s.to_90.text()}; final training success "
            f"{', '.join(f'{100 * v:.0f}%' for v in s.train_success)}; evaluation success "
            f"{', '.join(f'{100 * v:.0f}%' for v in s.eval_successes)}; evaluation return "
            f"{', '.join(f'{v:.1f}' for v in s.eval_returns)}"
        )
    in_space = verdicts(spatial, Context(control, record_3d))
    in_plane = verdicts(planar, Context(control_results(REACH_ID, eval_episodes), timing.read()))
    lines += ["", "The paper's claims on the spatial arm (the planar verdict in brackets):", ""]
    for claim in CLAIMS:
        parts = [
            f"{READINGS[v.reading].split(' (')[0].removeprefix('the ')} **{v.verdict}** [planar: {flat.verdict}]"
            + (f" ({v.numbers})" if v.numbers != "-" else "")
            for v, flat in zip(
                (v for v in in_space if v.claim is claim), (f for f in in_plane if f.claim is claim), strict=True
            )
        ]
        lines.append(f"- {claim.text} -> " + "; ".join(parts))
    return "\n".join(lines).rstrip()


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m twolink_edu.book.report", description=__doc__.split("\n\n")[0])
    parser.add_argument("--spatial", action="store_true", help="the runs on the spatial arm (chapter 11) instead")
    args = parser.parse_args(argv)  # an unknown option: argparse's one-line error, exit code 2
    print(spatial_markdown() if args.spatial else results_markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
