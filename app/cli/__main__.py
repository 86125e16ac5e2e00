"""``python -m app.cli``: the same program as the ``sfc-viewer`` script."""

import sys

from app.cli import main

sys.exit(main())
