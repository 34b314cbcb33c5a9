"""The physics of the control surface (docs/model.md), plain numpy/scipy, SI units.

From the bottom: :mod:`.units`, :mod:`.limits` (every allowed range), :mod:`.config`
(TOML configurations); :mod:`.geometry`, :mod:`.quadrature`, :mod:`.basis`,
:mod:`.structure`, :mod:`.thermal`, :mod:`.aero` (piston theory); :mod:`.surface` (the
plate's matrices) and :mod:`.system` (the reduced model, :func:`~.system.load_model`);
:mod:`.atmosphere`, :mod:`.edgeflow` (shock-expansion face states), :mod:`.heating`
(the chordwise wall-temperature field) and :mod:`.coupling` (field -> thermal stiffness).
"""
