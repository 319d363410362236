"""``python -m coopmj.cli``: the ``coopmj`` command."""

import sys

from . import main

sys.exit(main())
