"""Number options that click's ranges let through: ``nan`` and ``inf`` pass ``FloatRange(min=0)``.

``FINITE`` is any finite float; ``POSITIVE`` a finite float > 0 (frame rates,
scales); ``NON_NEGATIVE`` a finite float >= 0 (weights).  A bad value is a usage
error (exit status 2) before any file is read.
"""

from __future__ import annotations

import math

import click


class FiniteFloat(click.ParamType):
    """A finite float, optionally bounded below (``minimum``, inclusive unless ``open_minimum``)."""

    name = "float"

    def __init__(self, minimum: float | None = None, *, open_minimum: bool = False):
        self.minimum = minimum
        self.open_minimum = open_minimum

    def convert(self, value, param, ctx):
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        if self.minimum is not None:
            below = number <= self.minimum if self.open_minimum else number < self.minimum
            if below:
                relation = ">" if self.open_minimum else ">="
                self.fail(f"{value!r} is not {relation} {self.minimum:g}", param, ctx)
        return number


FINITE = FiniteFloat()
POSITIVE = FiniteFloat(0.0, open_minimum=True)
NON_NEGATIVE = FiniteFloat(0.0)
