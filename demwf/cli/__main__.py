"""``python -m demwf.cli``: the same as the ``demwf`` command."""

import sys

from demwf.cli import main

sys.exit(main())
