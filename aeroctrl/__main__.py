"""``python -m aeroctrl``: the ``aeroctrl`` command line."""

import sys

from .cli import main

sys.exit(main())
