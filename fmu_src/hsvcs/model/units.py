"""Unit conversions used at the edges (CLI options, plots, thesis comparisons).

Everything inside the package is SI; degrees Fahrenheit and feet appear only
where results are shown the way the thesis shows them.
"""

from __future__ import annotations

K_TO_DEGF = 1.8
"""degF per K of a temperature *difference* (T_ref is a rise, so no offset)."""

FT_TO_M = 0.3048
"""International foot in metres (exact)."""


def degf_to_k(delta_degf: float) -> float:
    """Temperature difference [degF] -> [K]."""
    return delta_degf / K_TO_DEGF
