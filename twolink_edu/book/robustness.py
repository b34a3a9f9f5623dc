"""How robust each verdict is (chapter 10): the paper's claims judged again with one thing changed.

* **Parameter noise set up otherwise** (the ``ablation`` runs): the claims about Fig. 7's
  parameter noise, with an ablation's runs in its place -- OpenAI Baselines' settings, a fixed
  delta, no LayerNorm, the Fig. 6 networks.
* **The sound reward** (the ``sound`` runs, ``ReachSound-v0``): every claim, on the five curves
  trained with a reward that a broken hold does not pay.
* **Model mismatch** (the ``mismatch`` runs): the paper's "stronger applicability", on arms that
  differ from the traditional controllers' model, with DDPG trained on each arm itself -- a claim of
  its own, since on the nominal arm the model is right and the claim cannot be tested.  It is judged
  against each controller apart: the IK controller (its loop closed in joint space) and the
  task-space controller (its loop closed on the measured tip).

Only finished curves count (every seed, the full budget: :func:`~twolink_edu.experiments.complete`);
a claim whose curves are not all finished is "not measured".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from twolink_edu import stats
from twolink_edu.book.verdicts import (
    CLAIMS,
    PAPER_FIGURES,
    PARAM,
    READINGS,
    Claim,
    Context,
    CurveSummary,
    Verdict,
    control_results,
    mean_within,
    per_seed,
    summarise,
    verdicts,
    with_sampled,
)
from twolink_edu.config import TUNING_EPISODES
from twolink_edu.runs import RESULTS_DIR, StoredRun
from twolink_edu.stats import FAILS, HOLDS, STATES


def sound_summaries(sound: Mapping[str, list[StoredRun]]) -> dict[str, CurveSummary]:
    """The ``sound`` curves' summaries under the keys of the paper's curves ("fig6/DDPG", "fig7/action noise", ...),
    the on-policy ones sampled."""
    from twolink_edu.experiments import EXPERIMENTS

    key = {curve: f"{figure}/{curve}" for figure in PAPER_FIGURES for curve in EXPERIMENTS[figure]}
    runs = {key[curve]: stored for curve, stored in sound.items()}
    summaries = {k: summarise(stored) for k, stored in runs.items()}
    with_sampled(summaries, runs)
    return summaries


def with_parameter_noise(summaries: Mapping[str, CurveSummary], ctx: Context, param: CurveSummary) -> list[Verdict]:
    """The claims about Fig. 7's parameter noise (both readings), with ``param`` in place of its runs."""
    return [v for v in verdicts({**summaries, PARAM: param}, ctx) if PARAM in v.claim.needs]


@dataclass(frozen=True)
class ArmResult:
    """One mismatched arm: DDPG trained on it (its seeds' evaluation success and return) and each controller, its
    gain tuned to the arm (``tuning``: each controller's sweep, :mod:`twolink_edu.tuning`; empty: default gains)."""

    arm: str
    ddpg_success: tuple[float, ...]
    ddpg_return: float
    control: Mapping[str, Any]  # controller name -> its EvalResult on this arm (the nominal model, the gain tuned)
    tuning: Mapping[str, Any] = field(default_factory=dict)  # controller name -> its Tuned sweep on this arm

    def state(self, controller: str) -> str:
        """Whether DDPG's seeds succeed more often on this arm than ``controller``: the 95% t-interval of their
        mean (cut to 0-100%) above its success rate (holds), at or below it (does not hold: at a controller's 100 %,
        or both at 0 %, DDPG cannot succeed more often), or straddling it (inconclusive).
        """
        return mean_within(self.ddpg_success, self.control[controller].success_rate + 1e-9, rate=True)

    def gain(self, controller: str) -> str:
        """``" (gain 0.3, tuned)"``, or ``""`` for a controller not tuned on this arm."""
        tuned = self.tuning.get(controller)
        return "" if tuned is None else f" (gain {tuned.gain:g}, tuned)"


def mismatch_results(
    mismatch: Mapping[str, list[StoredRun]], tuning_episodes: int = TUNING_EPISODES
) -> list[ArmResult]:
    """Each finished ``mismatch`` curve beside the traditional controllers (nominal model) on the same arm, each
    controller's gain tuned to the arm on its tuning set first (``tuning_episodes`` per gain), then scored on the
    runs' evaluation set."""
    from twolink_edu.envs import make_env
    from twolink_edu.task import ReachTask
    from twolink_edu.tuning import tune_all

    out = []
    for arm, runs in mismatch.items():
        evaluation = [r.meta["evaluation"] for r in runs]
        sizes = {e["episodes"] for e in evaluation}
        if len(sizes) != 1:
            raise ValueError(f"the {arm} runs were evaluated on different numbers of episodes ({sorted(sizes)})")
        (episodes,) = sizes  # every seed on one evaluation set, and the controllers on the same
        task = ReachTask(dims=make_env(runs[0].env).unwrapped.task.dims)  # the nominal model
        tuned = tune_all(runs[0].env, task, tuning_episodes)
        out.append(
            ArmResult(
                arm,
                tuple(e["success_rate"] for e in evaluation),
                float(np.mean([e["mean_return"] for e in evaluation])),
                control_results(runs[0].env, episodes, {name: t.gain for name, t in tuned.items()}),
                tuned,
            )
        )
    return out


def tuning_table(arms: list[ArmResult]) -> str:
    """A markdown table of every controller's sweep on every arm: its default gain, each gain's success and mean
    return on the tuning set (the chosen one in bold), and the chosen gain's on the evaluation set."""
    tuned = [(a, name, t) for a in arms for name, t in a.tuning.items()]
    if not tuned:
        return ""
    gains = list(dict.fromkeys(g for _, _, t in tuned for g in t.sweep))
    head = " | ".join(f"gain {g:g}" for g in gains)
    lines = [f"| arm | controller | default gain | tuning set: {head} | chosen gain | evaluation set, chosen gain |",
             "|---" * (len(gains) + 5) + "|"]  # fmt: skip
    for a, name, t in tuned:
        cells = []
        for g in gains:
            r = t.sweep.get(g)
            cell = "-" if r is None else f"{100 * r.success_rate:.0f}% / {r.mean_return:.1f}"
            cells.append(f"**{cell}**" if g == t.gain else cell)
        c = a.control[name]
        lines.append(f"| {a.arm} | {name} | {t.default:g} | {' | '.join(cells)} | {t.gain:g} | "
                     f"{100 * c.success_rate:.0f}% / {c.mean_return:.1f} |")  # fmt: skip
    return "\n".join(lines)


APPLICABILITY_CLAIM = 'DDPG has "stronger applicability" than traditional control.'
"""The paper's conclusion, tested only where the controllers' model is wrong: a row of its own."""
APPLICABILITY = (
    "on every mismatched arm, DDPG trained on that arm succeeds more often on the evaluation set than the "
    "controller given the nominal model (links of 100, no dynamics, no delay), its gain tuned to the arm on a tuning "
    "set apart from the evaluation set: the 95% t-interval of its seeds' "
    "mean above the controller's success rate on every arm (holds), at or below it on some arm (does not hold: a "
    "tie is not 'more often'), otherwise inconclusive; judged against each controller apart. Given the true arm a "
    "model-based controller would do as on the nominal one: this measures robustness to a wrong model, not "
    "learning against control"
)


def applicability(arms: list[ArmResult], expected: int | None = None) -> dict[str, str]:
    """Controller -> the state of "stronger applicability" against it on the arms (:data:`APPLICABILITY`).

    ``expected``: how many arms the experiment has; with fewer finished the verdict is "not measured".
    """
    if not arms:
        return {}
    if expected is not None and len(arms) < expected:
        return {name: "not measured" for name in arms[0].control}
    return {name: stats.all_of(a.state(name) for a in arms) for name in arms[0].control}


def arms_text(arms: list[ArmResult]) -> list[str]:
    """One line per arm: DDPG's seeds and each controller, with the state against each."""
    return [
        f"{a.arm}: DDPG {per_seed(a.ddpg_success, '%', 100, 0)} (return {a.ddpg_return:.1f}); "
        + "; ".join(
            f"{name}{a.gain(name)} {100 * c.success_rate:.0f}% (return {c.mean_return:.1f}): {a.state(name)}"
            for name, c in a.control.items()
        )
        for a in arms
    ]


LEVEL_CLAIMS = ('DDPG\'s reward is "stable at about 75".',)
"""Claims about a level of return that only the loophole pays: not judged on the sound reward (it pays at most 60)."""
COLUMNS = (
    "paper's reading",
    "task's reading",
    "Baselines-style parameter noise (return / success)",
    "sound reward (return / success)",
    "model mismatch",
)


@dataclass
class Robustness:
    """Every claim's verdicts, with the paper's set-up and with each change."""

    paper: list[Verdict]
    ablations: dict[str, list[Verdict]]  # ablation curve -> the parameter-noise claims with it in Fig. 7's place
    sound: list[Verdict]
    arms: list[ArmResult]
    arms_expected: int | None = None  # the mismatch experiment's arms: fewer finished, no verdict yet

    @property
    def applicability(self) -> dict[str, str]:
        """Controller -> the state of "stronger applicability" against it on the finished mismatched arms."""
        return applicability(self.arms, self.arms_expected)

    def _pair(self, found: list[Verdict], claim: Claim) -> str:
        by = {v.reading: v.verdict for v in found if v.claim is claim}
        return " / ".join(by.get(r, "-") for r in READINGS) if by else "-"

    def cells(self, claim: Claim) -> list[str]:
        """The table row of one claim: a verdict per column; a paper's-set-up verdict that a change turns says so."""
        paper = {
            v.reading: v.verdict
            + ("" if (turn := self.turned_by(claim, v.reading)) is None else f" (turned by {turn[0]})")
            for v in self.paper
            if v.claim is claim
        }
        baselines = self.ablations.get("Baselines settings")
        if PARAM not in claim.needs:
            ablation = "-"
        elif baselines is None:
            ablation = "not measured"
        else:
            ablation = self._pair(baselines, claim)
        sound = self._pair(self.sound, claim) if self.sound else "not measured"
        return [paper["return"], paper["success"], ablation, sound, "-"]

    def markdown(self) -> str:
        """The table claim x column, each cell a verdict; the numbers are in :meth:`numbers`.

        The last row, "stronger applicability", has a verdict in the model-mismatch column only (one per
        controller): on the nominal arm the controllers' model is right, so the claim cannot be tested there.
        """
        lines = ["| claim | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
        lines += [f"| {claim.text} | " + " | ".join(self.cells(claim)) + " |" for claim in CLAIMS]
        found = "; ".join(f"against the {name}: {state}" for name, state in self.applicability.items())
        lines.append(
            f"| {APPLICABILITY_CLAIM} | " + " | ".join(["-"] * (len(COLUMNS) - 1)) + f" | {found or 'not measured'} |"
        )
        return "\n".join(lines)

    def turned(self) -> dict[tuple[str, str], list[tuple[str, str]]]:
        """``(claim, reading)`` of each paper's-set-up verdict that a change turns -> ``[(change, its verdict)]``.

        A change is an ablation's curve (in Fig. 7's parameter noise's place) or "the sound reward"; a turn goes
        from holds to does not hold or back (a verdict that becomes inconclusive is not turned).
        """
        paper = {(v.claim.text, v.reading): v.verdict for v in self.paper}
        changed = [(curve, v) for curve, found in self.ablations.items() for v in found]
        changed += [("the sound reward", v) for v in self.sound]  # "stronger applicability" has no set-up to turn
        out: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for what, v in changed:
            before = paper[(v.claim.text, v.reading)]
            if {before, v.verdict} <= {HOLDS, FAILS} and before != v.verdict:
                out.setdefault((v.claim.text, v.reading), []).append((what, v.verdict))
        return out

    def turned_by(self, claim: Claim, reading: str) -> tuple[str, str] | None:
        """``("A, B and C", verdict)``: the changes that turn ``claim``'s paper's-set-up verdict under ``reading``, and
        what they turn it to (a turn goes from holds to does not hold or back, so all to the one verdict); None if none.
        """
        found = self.turned().get((claim.text, reading))
        if not found:
            return None
        *rest, last = [what for what, _ in found]
        return (f"{', '.join(rest)} and {last}" if rest else last), found[0][1]

    def changes(self) -> list[str]:
        """Each verdict that a change turns, against the paper's set-up under the same reading (none: [])."""
        paper = {(v.claim.text, v.reading): v.verdict for v in self.paper}
        return [
            f"{what}{' (parameter noise)' * (what in self.ablations)} turns {READINGS[reading]} of {claim!r} "
            f"from {paper[(claim, reading)]} to {verdict}"
            for (claim, reading), found in self.turned().items()
            for what, verdict in found
        ]

    def numbers(self) -> list[str]:
        """One line per measured verdict of the changed set-ups: what was measured."""
        out = []
        for curve, found in self.ablations.items():
            out += [f"{curve}, {v.reading} reading: {v.verdict} ({v.numbers})" for v in found]
        out += [
            f"sound reward, {_in_a_sentence(v.claim.text[:-1])}, {v.reading} reading: {v.verdict} ({v.numbers})"
            for v in self.sound
            if v.verdict not in ("-", "not measured")
        ]
        out += [f"model mismatch, {line}" for line in arms_text(self.arms)]
        return out


def _in_a_sentence(text: str) -> str:
    """A claim's text after a comma: its first word in lower case, unless it is an acronym ("DDPG", "A3C")."""
    return text[0].lower() + text[1:] if text[1:2].islower() else text


def readings_agree(found: list[Verdict]) -> tuple[int, int, int]:
    """``(agreeing, decided, claims)``: of the ``claims`` measured under both readings, the ``decided`` ones (holds or
    does not hold under both), and how many of those get the same verdict under both."""
    by: dict[str, dict[str, str]] = {}
    for v in found:
        by.setdefault(v.claim.text, {})[v.reading] = v.verdict
    measured = [b for b in by.values() if all(b.get(r) in STATES for r in READINGS)]
    judged = [b for b in measured if all(b[r] in (HOLDS, FAILS) for r in READINGS)]
    return sum(b["return"] == b["success"] for b in judged), len(judged), len(measured)


def robustness(
    summaries: Mapping[str, CurveSummary],
    ctx: Context,
    results_dir: Any = None,
    seeds: int = 5,
    episodes: int = 2000,
    finished: Mapping[str, Mapping[str, list[StoredRun]]] | None = None,
    tuning_episodes: int = TUNING_EPISODES,
) -> Robustness:
    """The verdicts of every claim with each change, from the finished runs in ``results_dir`` (the committed ones).

    ``summaries`` and ``ctx`` are the paper's curves and what the claims read besides (as for
    :func:`~twolink_edu.book.verdicts.verdicts`); a curve is finished with ``seeds`` runs of ``episodes``.
    ``finished``: the finished curves of ``ablation``, ``sound`` and ``mismatch`` by figure, when the caller has
    read them already (with :func:`~twolink_edu.experiments.complete`); otherwise they are read here.
    ``tuning_episodes``: each gain's episodes in the controllers' sweep on each mismatched arm.
    """
    from twolink_edu import experiments
    from twolink_edu.envs import REACH_SOUND_ID

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    if finished is None:
        finished = {f: experiments.complete(f, results_dir, seeds, episodes) for f in ("ablation", "sound", "mismatch")}
    ablations = {
        curve: with_parameter_noise(summaries, ctx, summarise(runs)) for curve, runs in finished["ablation"].items()
    }
    sound = []
    if finished["sound"]:
        episodes_eval = len(next(iter(ctx.control.values())).returns)
        sound_ctx = replace(ctx, control=control_results(REACH_SOUND_ID, episodes_eval))
        sound = [
            Verdict(v.claim, v.reading, "-", "-") if v.claim.text in LEVEL_CLAIMS else v
            for v in verdicts(sound_summaries(finished["sound"]), sound_ctx)
        ]
    arms = mismatch_results(finished["mismatch"], tuning_episodes)
    return Robustness(verdicts(summaries, ctx), ablations, sound, arms, len(experiments.EXPERIMENTS["mismatch"]))
