"""How robust each verdict is (chapter 10): the paper's claims judged again with one thing changed.

* **Parameter noise set up otherwise** (the ``ablation`` runs): the claims about Fig. 7's
  parameter noise, with an ablation's runs in its place -- OpenAI Baselines' settings, a fixed
  delta, no LayerNorm, the Fig. 6 networks.
* **The sound reward** (the ``sound`` runs, ``ReachSound-v0``): every claim, on the five curves
  trained with a reward that a broken hold does not pay.
* **Model mismatch** (the ``mismatch`` runs): the paper's "stronger applicability", on arms that
  differ from the IK controller's model, with DDPG trained on each arm itself -- a claim of its own,
  since on the nominal arm the model is right and the claim cannot be tested.

Only finished curves count (every seed, the full budget: :func:`~twolink_edu.experiments.complete`);
a claim whose curves are not all finished is "not measured".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from twolink_edu.book.verdicts import (
    CLAIMS,
    PAPER_FIGURES,
    PARAM,
    READINGS,
    Claim,
    CurveSummary,
    Verdict,
    summarise,
    verdicts,
)
from twolink_edu.runs import StoredRun


def sound_summaries(sound: Mapping[str, list[StoredRun]]) -> dict[str, CurveSummary]:
    """The ``sound`` curves' summaries under the keys of the paper's curves ("fig6/DDPG", "fig7/action noise", ...)."""
    from twolink_edu.experiments import EXPERIMENTS

    key = {curve: f"{figure}/{curve}" for figure in PAPER_FIGURES for curve in EXPERIMENTS[figure]}
    return {key[curve]: summarise(runs) for curve, runs in sound.items()}


def with_parameter_noise(summaries: Mapping[str, CurveSummary], ik: Any, param: CurveSummary) -> list[Verdict]:
    """The claims about Fig. 7's parameter noise (both readings), with ``param`` in place of its runs."""
    return [v for v in verdicts({**summaries, PARAM: param}, ik) if PARAM in v.claim.needs]


@dataclass(frozen=True)
class ArmResult:
    """One mismatched arm: DDPG trained on it (its seeds' evaluation success and return) and the IK controller."""

    arm: str
    ddpg_success: tuple[float, ...]
    ddpg_return: float
    ik_success: float
    ik_return: float

    @property
    def ddpg_wins(self) -> bool:
        """Whether DDPG's seeds, on average, succeed more often on this arm than the IK controller."""
        return float(np.mean(self.ddpg_success)) > self.ik_success


def mismatch_results(mismatch: Mapping[str, list[StoredRun]]) -> list[ArmResult]:
    """Each finished ``mismatch`` curve beside the IK controller (nominal model) on the same arm and episodes."""
    from twolink_edu.control import IKController
    from twolink_edu.evaluation import evaluate

    out = []
    for arm, runs in mismatch.items():
        evaluation = [r.meta["evaluation"] for r in runs]
        sizes = {e["episodes"] for e in evaluation}
        if len(sizes) != 1:
            raise ValueError(f"the {arm} runs were evaluated on different numbers of episodes ({sorted(sizes)})")
        (episodes,) = sizes  # every seed on one evaluation set, and the IK controller on the same
        ik = evaluate(IKController(), runs[0].env, episodes=episodes)
        out.append(
            ArmResult(
                arm,
                tuple(e["success_rate"] for e in evaluation),
                float(np.mean([e["mean_return"] for e in evaluation])),
                ik.success_rate,
                ik.mean_return,
            )
        )
    return out


APPLICABILITY_CLAIM = 'DDPG has "stronger applicability" than traditional control.'
"""The paper's conclusion, tested only where the IK controller's model is wrong: a row of its own."""
APPLICABILITY = (
    "on every mismatched arm, DDPG trained on that arm succeeds more often on the evaluation set (seed mean) than "
    "the IK controller given the nominal model (links of 100, no dynamics). Given the true links the IK controller "
    "would succeed as it does on the nominal arm: this measures robustness to a wrong model, not learning against "
    "control"
)


def applicability_verdict(arms: list[ArmResult], expected: int | None = None) -> tuple[str, str]:
    """``(numbers, verdict)`` of "stronger applicability" on the mismatched arms (criterion: :data:`APPLICABILITY`).

    ``expected``: how many arms the experiment has; with fewer finished the verdict is "not measured".
    """
    if not arms:
        return "-", "not measured"
    numbers = "; ".join(
        f"{a.arm}: DDPG {100 * np.mean(a.ddpg_success):.0f}% (return {a.ddpg_return:.1f}), "
        f"IK {100 * a.ik_success:.0f}% (return {a.ik_return:.1f})"
        for a in arms
    )
    if expected is not None and len(arms) < expected:
        return numbers, "not measured"
    holds = all(a.ddpg_wins for a in arms)
    return numbers, "holds" if holds else "does not hold"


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
    def applicability(self) -> tuple[str, str]:
        """``(numbers, verdict)`` of "stronger applicability" on the finished mismatched arms."""
        return applicability_verdict(self.arms, self.arms_expected)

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

        The last row, "stronger applicability", has a verdict in the model-mismatch column only: on the
        nominal arm the IK controller's model is right, so the claim cannot be tested there.
        """
        lines = ["| claim | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
        lines += [f"| {claim.text} | " + " | ".join(self.cells(claim)) + " |" for claim in CLAIMS]
        lines.append(
            f"| {APPLICABILITY_CLAIM} | " + " | ".join(["-"] * (len(COLUMNS) - 1)) + f" | {self.applicability[1]} |"
        )
        return "\n".join(lines)

    def turned(self) -> dict[tuple[str, str], list[tuple[str, str]]]:
        """``(claim, reading)`` of each paper's-set-up verdict that a change turns -> ``[(change, its verdict)]``.

        A change is an ablation's curve (in Fig. 7's parameter noise's place) or "the sound reward".
        """
        paper = {(v.claim.text, v.reading): v.verdict for v in self.paper}
        changed = [(curve, v) for curve, found in self.ablations.items() for v in found]
        changed += [("the sound reward", v) for v in self.sound]  # "stronger applicability" has no set-up to turn
        out: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for what, v in changed:
            before = paper[(v.claim.text, v.reading)]
            if {before, v.verdict} <= {"holds", "does not hold"} and before != v.verdict:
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
        numbers, verdict = self.applicability
        if self.arms:
            out.append(f"model mismatch, {APPLICABILITY_CLAIM[:-1]}: {verdict} ({numbers})")
        return out


def _in_a_sentence(text: str) -> str:
    """A claim's text after a comma: its first word in lower case, unless it is an acronym ("DDPG", "A3C")."""
    return text[0].lower() + text[1:] if text[1:2].islower() else text


def readings_agree(found: list[Verdict]) -> tuple[int, int]:
    """Of the claims with a verdict under both readings, how many get the same one: ``(agreeing, claims)``."""
    by: dict[str, dict[str, str]] = {}
    for v in found:
        by.setdefault(v.claim.text, {})[v.reading] = v.verdict
    judged = [b for b in by.values() if all(b.get(r) in ("holds", "does not hold") for r in READINGS)]
    return sum(b["return"] == b["success"] for b in judged), len(judged)


def robustness(
    summaries: Mapping[str, CurveSummary],
    ik: Any,
    results_dir: Any = None,
    seeds: int = 5,
    episodes: int = 2000,
    finished: Mapping[str, Mapping[str, list[StoredRun]]] | None = None,
) -> Robustness:
    """The verdicts of every claim with each change, from the finished runs in ``results_dir`` (the committed ones).

    ``summaries`` and ``ik`` are the paper's curves and the IK controller on the evaluation set (as for
    :func:`~twolink_edu.book.verdicts.verdicts`); a curve is finished with ``seeds`` runs of ``episodes``.
    ``finished``: the finished curves of ``ablation``, ``sound`` and ``mismatch`` by figure, when the caller has
    read them already (with :func:`~twolink_edu.experiments.complete`); otherwise they are read here.
    """
    from twolink_edu import experiments
    from twolink_edu.control import IKController
    from twolink_edu.envs import REACH_SOUND_ID
    from twolink_edu.evaluation import evaluate

    results_dir = experiments.RESULTS_DIR if results_dir is None else results_dir
    if finished is None:
        finished = {f: experiments.complete(f, results_dir, seeds, episodes) for f in ("ablation", "sound", "mismatch")}
    ablations = {
        curve: with_parameter_noise(summaries, ik, summarise(runs)) for curve, runs in finished["ablation"].items()
    }
    sound = []
    if finished["sound"]:
        ik_sound = evaluate(IKController(), REACH_SOUND_ID, episodes=len(ik.returns))
        sound = [
            Verdict(v.claim, v.reading, "-", "-") if v.claim.text in LEVEL_CLAIMS else v
            for v in verdicts(sound_summaries(finished["sound"]), ik_sound)
        ]
    arms = mismatch_results(finished["mismatch"])
    return Robustness(verdicts(summaries, ik), ablations, sound, arms, len(experiments.EXPERIMENTS["mismatch"]))
