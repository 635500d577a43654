"""``python -m mbcdr_pin.cli``: the ``mbcdr`` command."""

import sys

from . import main

sys.exit(main())
