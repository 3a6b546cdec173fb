"""``python -m tidykb.cli``: the same as the ``tidykb`` command."""
from __future__ import annotations

import sys

from tidykb.cli import main

sys.exit(main())
