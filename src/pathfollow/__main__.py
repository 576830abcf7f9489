"""``python -m pathfollow`` is the ``pathfollow`` command."""

import sys

from .cli import main

sys.exit(main())
