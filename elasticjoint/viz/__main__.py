"""``python -m elasticjoint.viz screenshot|replay ...`` runs the command line."""

import sys

from .command import _main

sys.exit(_main())
