"""Checking FMUs against references computed without their code (docs/fmu.md).

:mod:`.scenarios` (the reference scenarios and ``hsvcs check-fmu``), :mod:`.crosscheck`
(``hsvcs crosscheck``: FMUs x importing hosts), :mod:`.hostrun` (running an FMU in a
host subprocess; ``cdriver.c`` is our plain C FMI 2.0 host).
"""
