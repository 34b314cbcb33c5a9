"""Questions answered with the model (docs/analysis.md).

:mod:`.flutter` (the p-method) and :mod:`.boundary` (flutter points, boundaries, critical
temperatures, margins); :mod:`.typical_section` (closed-form check); :mod:`.statespace`
and :mod:`.response` (linear systems, time responses); :mod:`.trajectory`,
:mod:`.heating_history` and :mod:`.manoeuvre` (flights); :mod:`.sweep`, :mod:`.studies`
and :mod:`.fig15` (parameter studies and the thesis' figures); :mod:`.plots`.
"""
