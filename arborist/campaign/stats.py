"""Rates with their confidence intervals (Wilson score interval, through scipy)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Rate", "wilson_interval"]


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a success rate; (0, 1) for no trials."""
    if trials < 0 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest

    interval = binomtest(successes, trials).proportion_ci(confidence, method="wilson")
    return max(0.0, float(interval.low)), min(1.0, float(interval.high))


@dataclass(frozen=True)
class Rate:
    """k of n, with its 95 % Wilson interval."""

    successes: int
    trials: int

    @property
    def value(self) -> float:
        """k / n (nan for no trials)."""
        return self.successes / self.trials if self.trials else float("nan")

    @property
    def interval(self) -> tuple[float, float]:
        """The 95 % Wilson interval (low, high)."""
        return wilson_interval(self.successes, self.trials)

    def __str__(self) -> str:
        low, high = self.interval
        return f"{self.value:.1%} ({self.successes}/{self.trials}, 95 % CI {low:.1%}-{high:.1%})"
