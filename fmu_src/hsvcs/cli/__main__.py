"""``python -m hsvcs.cli``: the ``hsvcs`` command."""

from .commands import main

raise SystemExit(main())
