"""The rules that decide a claim from metrics, each with the test that goes with it.

A rule reads metrics from one or more runs (the seeds of a sweep) and returns an
:class:`Outcome`: a verdict, our figure as a reader should see it, and the statistic behind
the verdict. Verdicts are computed here only; no plugin writes one.

- ``value``: a measured value within a tolerance (``at_least`` / ``at_most``), averaged over
  runs. Holds or does not hold.
- ``rate``: a success rate whose 95 % Clopper-Pearson interval lies above ``at_least`` (holds),
  below it (does not hold), or straddles it (unresolved). Successes and trials are summed
  over runs.
- ``rate_difference``: ``a``'s success rate minus ``b``'s, with Newcombe's 95 % interval
  (from Wilson intervals) against the margin ``at_least``: above, below, or straddling it.
- ``paired``: metrics paired by the parts of their keys that ``*`` matches (and by run),
  ``expect: less`` or ``greater`` for ``a`` against ``b``, a one-sided sign or Wilcoxon
  signed-rank test each way: holds when the expected direction has ``p < alpha``, does not
  hold when the opposite one has, else unresolved.
- ``untested``: a claim this project cannot test here, with the reason.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from robossl.stats import binomial_interval, paired_p, rate_difference_interval

__all__ = [
    "VERDICTS",
    "Outcome",
    "Paired",
    "Rate",
    "RateDifference",
    "Rule",
    "Untested",
    "Value",
    "matching_keys",
]

#: every verdict, in the order tables count them.
VERDICTS = ("holds", "does not hold", "unresolved", "untested", "not measured")

Runs = Sequence[Mapping[str, float]]


@dataclass(frozen=True)
class Outcome:
    """A rule applied to metrics: the verdict, our figure and the statistic behind it."""

    verdict: str
    ours: str
    detail: str = ""


class _Rule(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    def metric_patterns(self) -> list[str]:
        """The metric keys (or ``*`` patterns) this rule reads."""
        return []

    def measurable(self, metrics: Mapping[str, float]) -> bool:
        """Whether one run's metrics hold everything this rule reads."""
        patterns = self.metric_patterns()
        return bool(patterns) and all(_matches(p, metrics) for p in patterns)


class Value(_Rule):
    """A value within a tolerance."""

    test: Literal["value"]
    metric: str
    at_least: float | None = None
    at_most: float | None = None
    unit: str = ""

    def metric_patterns(self) -> list[str]:
        return [self.metric]

    def decide(self, runs: Runs) -> Outcome:
        values = [r[self.metric] for r in runs if _finite(r.get(self.metric))]
        if not values:
            return Outcome("not measured", "-")
        mean = sum(values) / len(values)
        ok = (self.at_least is None or mean >= self.at_least) and (
            self.at_most is None or mean <= self.at_most
        )
        bounds = [f">= {self.at_least:g}"] if self.at_least is not None else []
        bounds += [f"<= {self.at_most:g}"] if self.at_most is not None else []
        runs_note = f" (mean of {len(values)} runs)" if len(values) > 1 else ""
        ours = f"{mean:.4g}{' ' + self.unit if self.unit else ''}{runs_note}"
        return Outcome("holds" if ok else "does not hold", ours, f"needs {' and '.join(bounds)}")


class Counts(BaseModel):
    """Where a success count lives: a ``successes`` metric, or a ``rate`` metric, and the
    ``trials`` (a metric key, or a number when the protocol fixes it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    successes: str | None = None
    rate: str | None = None
    trials: str | int

    @model_validator(mode="after")
    def _one_source(self) -> Counts:
        if (self.successes is None) == (self.rate is None):
            raise ValueError("give exactly one of `successes` and `rate`")
        return self

    def keys(self) -> list[str]:
        return [k for k in (self.successes, self.rate, self.trials) if isinstance(k, str)]

    def total(self, runs: Runs) -> tuple[int, int] | None:
        """Successes and trials summed over the runs that hold them."""
        found = []
        for r in runs:
            n = self.trials if isinstance(self.trials, int) else r.get(self.trials)
            value = r.get(self.successes or self.rate)
            if _finite(n) and _finite(value):
                found.append((value if self.successes else value * n, n))
        if not found:
            return None
        return int(round(sum(s for s, _ in found))), int(round(sum(n for _, n in found)))


class Rate(_Rule):
    """A success rate against a threshold, with its binomial interval."""

    test: Literal["rate"]
    counts: Counts
    at_least: float = Field(ge=0.0, le=1.0)

    def metric_patterns(self) -> list[str]:
        return self.counts.keys()

    def decide(self, runs: Runs) -> Outcome:
        total = self.counts.total(runs)
        if total is None or total[1] == 0:
            return Outcome("not measured", "-")
        k, n = total
        lo, hi = binomial_interval(k, n)
        ours = f"{k}/{n} = {k / n:.0%} [{lo:.0%}, {hi:.0%}]"
        detail = f"95% Clopper-Pearson interval against {self.at_least:.0%}"
        return Outcome(_against(lo, hi, self.at_least), ours, detail)


class RateDifference(_Rule):
    """``a``'s success rate minus ``b``'s against a margin, with Newcombe's interval."""

    test: Literal["rate_difference"]
    a: Counts
    b: Counts
    at_least: float = Field(default=0.0, ge=-1.0, le=1.0)

    def metric_patterns(self) -> list[str]:
        return self.a.keys() + self.b.keys()

    def decide(self, runs: Runs) -> Outcome:
        a, b = self.a.total(runs), self.b.total(runs)
        if a is None or b is None or a[1] == 0 or b[1] == 0:
            return Outcome("not measured", "-")
        lo, hi = rate_difference_interval(*a, *b)
        diff = a[0] / a[1] - b[0] / b[1]
        ours = f"{a[0]}/{a[1]} vs {b[0]}/{b[1]}: {diff:+.0%} [{lo:+.0%}, {hi:+.0%}]"
        detail = f"95% Newcombe interval of the difference against {self.at_least:+.0%}"
        return Outcome(_against(lo, hi, self.at_least), ours, detail)


class Paired(_Rule):
    """``a`` against ``b`` paired over runs and over the parts ``*`` matches."""

    test: Literal["paired"]
    a: str
    b: str
    expect: Literal["less", "greater"]
    method: Literal["sign", "wilcoxon"] = "wilcoxon"
    alpha: float = Field(default=0.05, gt=0.0, lt=1.0)

    def metric_patterns(self) -> list[str]:
        return [self.a, self.b]

    def pairs(self, runs: Runs) -> list[tuple[float, float]]:
        """``(a, b)`` values of every run and every key both patterns match with equal parts."""
        out = []
        for metrics in runs:
            a_parts = matching_keys(self.a, metrics)
            b_parts = matching_keys(self.b, metrics)
            for parts in sorted(set(a_parts) & set(b_parts)):
                a, b = metrics[a_parts[parts]], metrics[b_parts[parts]]
                if _finite(a) and _finite(b):
                    out.append((a, b))
        return out

    def decide(self, runs: Runs) -> Outcome:
        pairs = self.pairs(runs)
        if not pairs:
            return Outcome("not measured", "-")
        wins = sum(a < b if self.expect == "less" else a > b for a, b in pairs)
        ties = sum(a == b for a, b in pairs)
        a, b = [x for x, _ in pairs], [y for _, y in pairs]
        p_expected = paired_p(a, b, self.expect, self.method)
        p_opposite = paired_p(a, b, "greater" if self.expect == "less" else "less", self.method)
        if p_expected < self.alpha:
            verdict = "holds"
        elif p_opposite < self.alpha:
            verdict = "does not hold"
        else:
            verdict = "unresolved"
        ours = f"a {self.expect} than b in {wins} of {len(pairs)} pairs"
        ours += f" ({ties} ties)" if ties else ""
        p = p_expected if verdict != "does not hold" else p_opposite
        return Outcome(verdict, ours, f"one-sided {self.method} p = {p:.3g} (alpha {self.alpha})")


class Untested(_Rule):
    """A claim this project cannot test here."""

    test: Literal["untested"]
    reason: str

    def decide(self, runs: Runs) -> Outcome:
        return Outcome("untested", "-", self.reason)


Rule = Annotated[Value | Rate | RateDifference | Paired | Untested, Field(discriminator="test")]


def _against(lo: float, hi: float, threshold: float) -> str:
    if lo >= threshold:
        return "holds"
    if hi < threshold:
        return "does not hold"
    return "unresolved"


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def _regex(pattern: str) -> re.Pattern[str]:
    return re.compile("^" + "(.*?)".join(re.escape(p) for p in pattern.split("*")) + "$")


def matching_keys(pattern: str, metrics: Mapping[str, float]) -> dict[tuple[str, ...], str]:
    """The keys ``pattern`` matches, by what its ``*`` parts matched (``()`` for a plain key)."""
    regex = _regex(pattern)
    found = {}
    for key in metrics:
        match = regex.match(key)
        if match:
            found[match.groups()] = key
    return found


def _matches(pattern: str, metrics: Mapping[str, float]) -> bool:
    regex = _regex(pattern)
    return any(regex.match(key) for key in metrics)
