"""Verdicts of a reproduction item, computed from claims (issue 14 §4).

A claim compares one of our numbers with what the seed says. A *direction* claim holds when our
result goes the seed's way (an ordering, a sign, a yes/no the seed states); a *magnitude* claim
holds when our number is within a stated tolerance of the seed's printed value. The item's verdict
follows from its claims only:

- "reproduced": every direction claim and every magnitude claim holds, and there is at least one
  magnitude claim (a number the seed prints);
- "reproduced in direction only": every direction claim holds, and some magnitude claim does not
  or the seed prints no number to compare with;
- "not reproduced": a direction claim fails, or the item has only magnitude claims and one fails,
  or the experiment gave nothing to judge (no claim could be evaluated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

Kind = Literal["direction", "magnitude"]
REPRODUCED = "reproduced"
DIRECTION_ONLY = "reproduced in direction only"
NOT_REPRODUCED = "not reproduced"
VERDICTS = (REPRODUCED, DIRECTION_ONLY, NOT_REPRODUCED)


@dataclass(frozen=True)
class Claim:
    """One comparison: what is checked, ours beside the paper's, and whether it holds."""

    kind: Kind
    text: str
    ours: str
    paper: str
    holds: bool


@dataclass
class Evaluation:
    """The claims of one item, plus figures and notes gathered while evaluating it."""

    claims: list[Claim] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)  # paths of PNGs to show beside the item
    notes: list[str] = field(default_factory=list)

    def direction(self, text: str, holds: bool, ours: str, paper: str) -> None:
        """Add a direction claim (an ordering or a yes/no of the seed)."""
        self.claims.append(Claim("direction", text, ours, paper, bool(holds)))

    def ordered(self, text: str, low: float, high: float, names: tuple[str, str], paper: str) -> None:
        """Direction claim ``low < high`` on two of our numbers, shown with their names."""
        ok = _finite(low) and _finite(high) and low < high
        self.direction(
            text, ok, f"{names[0]} {fmt(low)} < {names[1]} {fmt(high)}: {'yes' if ok else 'no'}", paper
        )

    def within(self, text: str, ours: float, paper: float, rel_tol: float, unit: str = "") -> None:
        """Magnitude claim: |ours - paper| <= rel_tol |paper|."""
        ok = _finite(ours) and abs(ours - paper) <= rel_tol * abs(paper)
        rel = (ours - paper) / abs(paper) if _finite(ours) and paper != 0 else math.nan
        self.claims.append(
            Claim(
                "magnitude",
                f"{text} (tolerance ±{rel_tol:.0%})",
                f"{fmt(ours)}{unit} ({rel:+.0%})" if _finite(rel) else f"{fmt(ours)}{unit}",
                f"{fmt(paper)}{unit}",
                ok,
            )
        )

    def below(self, text: str, ours: float, limit: float, unit: str = "", paper: str = "") -> None:
        """Magnitude claim: ours <= limit (a bound the seed prints, e.g. "under 30 s")."""
        ok = _finite(ours) and ours <= limit
        self.claims.append(
            Claim("magnitude", text, f"{fmt(ours)}{unit}", paper or f"<= {fmt(limit)}{unit}", ok)
        )

    def missing(self, what: str) -> None:
        """Note that an input is missing: the item cannot be judged on it."""
        self.notes.append(f"missing: {what}")


def _finite(x: float) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def fmt(x: float) -> str:
    """A number rounded to 3 significant digits ('-' when not finite)."""
    if not _finite(x):
        return "-"
    x = float(x)
    if x != 0 and (abs(x) >= 1e5 or abs(x) < 1e-3):
        return f"{x:.3g}"
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def verdict(claims: list[Claim]) -> str:
    """The item's verdict from its claims (module docstring)."""
    if not claims:
        return NOT_REPRODUCED
    directions = [c for c in claims if c.kind == "direction"]
    magnitudes = [c for c in claims if c.kind == "magnitude"]
    if not all(c.holds for c in directions):
        return NOT_REPRODUCED
    if magnitudes and all(c.holds for c in magnitudes):
        return REPRODUCED
    return DIRECTION_ONLY if directions else NOT_REPRODUCED


def reason(claims: list[Claim], notes: list[str]) -> str:
    """The verdict in words: the failing claims first (ours beside the paper's), else what held."""
    if not claims:
        return "; ".join(notes) or "nothing to judge"
    failed = [c for c in claims if not c.holds]
    shown = failed or claims
    head = "fails: " if failed else "holds: "
    return head + "; ".join(f"{c.text}: ours {c.ours}, paper {c.paper}" for c in shown)
