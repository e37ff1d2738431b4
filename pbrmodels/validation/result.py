"""What a check returns, and the report that gathers them."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

#: verdicts a check can give; only ``"fail"`` makes a report fail
VERDICTS = ("pass", "fail", "skip")

#: arrays larger than this many numbers are left out of ``validation.json`` (the plots show them)
MAX_JSON_ARRAY = 4096


@dataclasses.dataclass
class CheckResult:
    """The outcome of one check.

    Attributes
    ----------
    name : str
        Short identifier, e.g. ``"chi2[θi=45°]"``; the CLI names a failing check by it.
    claim : str
        What the check asserts, in one sentence.
    statistic : float
        The measured number the verdict rests on (NaN when the check was skipped).
    threshold : float
        The bound ``statistic`` is held to (its direction is in ``claim``).
    verdict : str
        ``"pass"``, ``"fail"`` or ``"skip"`` (not applicable; ``message`` says why).
    message : str
        One line for a reader: what was measured, or why it failed or was skipped.
    data : dict
        Numbers behind the plots (NumPy arrays or plain values).
    seconds : float
        Wall-clock time the check took (NaN when not measured).
    """

    name: str
    claim: str
    statistic: float
    threshold: float
    verdict: str
    message: str = ""
    data: dict = dataclasses.field(default_factory=dict)
    seconds: float = math.nan

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")

    @property
    def passed(self) -> bool:
        """True unless the verdict is ``"fail"``."""
        return self.verdict != "fail"

    def as_dict(self, data: bool = True) -> dict:
        """JSON-ready form (large arrays replaced by their shape; no ``data`` when ``data`` is False)."""
        out = {
            "name": self.name,
            "claim": self.claim,
            "statistic": _json_value(self.statistic),
            "threshold": _json_value(self.threshold),
            "verdict": self.verdict,
            "message": self.message,
            "seconds": _json_value(self.seconds),
        }
        if data:
            out["data"] = {key: _json_value(value) for key, value in self.data.items()}
        return out


def skipped(name: str, claim: str, why: str) -> CheckResult:
    """A check that does not apply to this BSDF or variant."""
    return CheckResult(name, claim, math.nan, math.nan, "skip", why)


def judged(name: str, claim: str, statistic: float, threshold: float, ok: bool, message: str,
           data: dict | None = None) -> CheckResult:
    """A check with a verdict: ``ok`` decides pass or fail (a NaN statistic fails)."""
    ok = bool(ok) and not (isinstance(statistic, float) and math.isnan(statistic))
    return CheckResult(name, claim, float(statistic), float(threshold), "pass" if ok else "fail",
                       message, data or {})


@dataclasses.dataclass
class Report:
    """Every check run on one BSDF.

    Attributes
    ----------
    bsdf : dict
        The ``load_dict`` dictionary that was validated.
    variant : str
        The Mitsuba variant the checks ran in.
    quick : bool
        Whether the reduced (faster, less powerful) settings were used.
    checks : list of CheckResult
        In the order they ran.
    lobes : list of dict
        f·cos θo in the plane of incidence at the χ² test's incident angles
        (:func:`pbrmodels.validation.lobes.plane_of_incidence`), for the polar plots.
    """

    bsdf: dict
    variant: str
    quick: bool
    checks: list = dataclasses.field(default_factory=list)
    lobes: list = dataclasses.field(default_factory=list)

    @property
    def passed(self) -> bool:
        """True when no check failed (skipped checks do not fail a report)."""
        return all(check.passed for check in self.checks)

    @property
    def failures(self) -> list:
        """The checks whose verdict is ``"fail"``."""
        return [check for check in self.checks if not check.passed]

    def __getitem__(self, name: str) -> CheckResult:
        for check in self.checks:
            if check.name == name:
                return check
        raise KeyError(name)

    def summary(self) -> str:
        """A plain-text table, one check per line, then the overall verdict."""
        width = max([len(c.name) for c in self.checks] + [5])
        lines = [f"{'check':<{width}}  verdict  statistic   threshold   time    message"]
        for c in self.checks:
            lines.append(f"{c.name:<{width}}  {c.verdict:<7}  {_fmt(c.statistic):<10}  "
                         f"{_fmt(c.threshold):<10}  {_fmt(c.seconds, '.1f') + 's':<6}  {c.message}")
        failed = [c.name for c in self.failures]
        skips = sum(c.verdict == "skip" for c in self.checks)
        passes = len(self.checks) - skips - len(failed)
        lines.append(("FAILED: " + ", ".join(failed) + f" ({passes} passed, {skips} skipped)") if failed else
                     f"all checks passed ({passes} passed, {skips} skipped)")
        return "\n".join(lines)

    def as_dict(self, data: bool = True) -> dict:
        """JSON-ready form of the whole report (what ``validation.json`` holds); ``data=False``
        leaves out the numbers behind the plots."""
        out = {
            "bsdf": self.bsdf,
            "variant": self.variant,
            "quick": self.quick,
            "passed": self.passed,
            "failed": [c.name for c in self.failures],
            "checks": [c.as_dict(data) for c in self.checks],
        }
        if data:
            out["lobes"] = [_json_value(lobe) for lobe in self.lobes]
        return out


def _fmt(x: float, spec: str = ".4g") -> str:
    return "-" if isinstance(x, float) and math.isnan(x) else format(x, spec)


def _json_value(value: Any):
    if isinstance(value, np.ndarray):
        if value.size > MAX_JSON_ARRAY:
            return {"omitted": "array too large for JSON, see index.html", "shape": list(value.shape)}
        return _json_value(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_json_value(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json_value(v) for k, v in value.items()}
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)  # JSON has no NaN or Inf
    return value
