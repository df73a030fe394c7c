"""``python -m btr.cli``: the ``btr`` command."""
import sys

from . import main

sys.exit(main())
