"""Numbers quoted in the docs, checked to the precision they are quoted with.

A page quotes a run's number to some digits. The check accepts the run's value when it is
within one unit of the quote's last digit: the half unit of the quote's own rounding, and
as much again for the last digits that another processor's rounding moves (another
OpenBLAS kernel, another SIMD path, another compiler's contraction). A number from a run
that amplifies rounding (a chattering one) is quoted with the digits that survive, and its
page says so; where the page states a relative precision, the check uses that instead.
Counts (integers given as ``int``) must be equal.

With ``FINEMOTION_QUOTED_LOG`` set to a file, every check appends the values it compared
to it, one JSON line each (``tests/perturbed_arithmetic.py`` compares these between runs
under perturbed arithmetic).
"""

from __future__ import annotations

import json
import math
import os
import re
import string

NUMBER = re.compile(r"(?<![\w.])(?<!\d\.)-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w])")
"""A number as the docs and the printed outputs write it: ``12``, ``-0.0453``, ``4.62e-05``
(never the digits inside a name such as ``RK4`` or ``x86``)."""


def unit(quoted: str) -> float:
    """One unit of a quoted number's last digit: ``'1.03'`` -> 0.01, ``'4.6e-05'`` ->
    1e-06, ``'12'`` -> 1."""
    mantissa, _, exponent = quoted.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def is_count(quoted: str) -> bool:
    return re.fullmatch(r"-?\d+", quoted) is not None


def close(quoted: str, value: float, *, rel: float = 0.0, count: bool = False) -> bool:
    """Whether ``value`` is what ``quoted`` says, to its precision (see the module)."""
    q = float(quoted)
    if count:
        return q == value
    if not (math.isfinite(value) and math.isfinite(q)):
        return False
    return abs(value - q) <= max(unit(quoted), rel * abs(q)) * (1 + 1e-12)


def _log(where: str, values: list[float]) -> None:
    path = os.environ.get("FINEMOTION_QUOTED_LOG")
    if path:
        with open(path, "a") as f:
            f.write(json.dumps({"where": where, "values": values}) + "\n")


class Quote:
    """What a page must say: a template (``str.format`` fields with their format specs,
    as the page writes the numbers) and the run's values at full precision.

    ``rel``: a relative precision the page states for these numbers (0: one unit of the
    last quoted digit). ``int`` values are counts, which must be equal.
    """

    def __init__(self, template: str, *values: float, rel: float = 0.0) -> None:
        self.template, self.values, self.rel = template, values, rel

    def __str__(self) -> str:
        return self.template.format(*self.values)

    def _pattern(self) -> re.Pattern[str]:
        parts = []
        for literal, field, _, _ in string.Formatter().parse(self.template):
            parts.append(re.escape(literal))
            if field is not None:
                parts.append(f"({NUMBER.pattern})")
        return re.compile("".join(parts))

    def found_in(self, text: str) -> bool:
        """Whether the text says this, each number within its precision."""
        for match in self._pattern().finditer(text):
            if all(
                close(q, float(v), rel=self.rel, count=isinstance(v, int))
                for q, v in zip(match.groups(), self.values, strict=True)
            ):
                return True
        return False


def present(text: str, expected: list[str | Quote], where: str) -> None:
    """Every expected string is in the text (``str`` to the letter; a `Quote` with its
    numbers to their precision)."""
    missing = []
    for item in expected:
        if isinstance(item, Quote):
            _log(f"{where}: {item.template}", [float(v) for v in item.values])
            if not item.found_in(text):
                missing.append(str(item))
        elif item not in text:
            missing.append(item)
    assert missing == [], f"{where} does not say what the run measured: {missing}"


def same_output(shown: str, printed: str, where: str, *, rel: float = 0.0) -> None:
    """What a page shows a block printing is what it printed: the same words, and each
    number within one unit of the shown number's last digit (or ``rel``); counts equal
    unless ``rel`` is given (a stated precision covers every number)."""
    shown_numbers, printed_numbers = NUMBER.findall(shown), NUMBER.findall(printed)
    shown_words, printed_words = NUMBER.sub("#", shown), NUMBER.sub("#", printed)
    assert shown_words.splitlines() == printed_words.splitlines(), (
        f"{where} prints what its page does not show:\n{printed}"
    )
    _log(where, [float(p) for p in printed_numbers])
    wrong = [
        f"{s} (printed {p})"
        for s, p in zip(shown_numbers, printed_numbers, strict=True)
        if not close(s, float(p), rel=rel, count=is_count(s) and not rel)
    ]
    assert wrong == [], (
        f"{where} shows numbers its run does not print, beyond their precision: {wrong}\n"
        f"printed:\n{printed}"
    )
