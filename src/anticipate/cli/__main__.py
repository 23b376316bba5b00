"""``python -m anticipate.cli``: the ``anticipate`` command."""

import sys

from anticipate.cli import main

sys.exit(main())
