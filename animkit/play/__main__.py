"""``python -m animkit.play FILE ...``: the same as ``animkit play FILE ...``."""

import sys

from .command import main

sys.exit(main())
