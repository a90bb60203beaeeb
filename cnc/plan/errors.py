"""Errors of the scheduler."""

from __future__ import annotations


class InfeasibleSpan(ValueError):
    """No integer-period profile exists for this span (e.g. v_start = 80, v_end = 70 mm/s
    over 0.05 mm, which would last less than one period at any admissible speed).

    The look-ahead must never produce such a span: merge it into a neighbour."""
