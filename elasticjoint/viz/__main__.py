"""``python -m elasticjoint.viz screenshot|replay ...`` runs the command line."""

import sys

from .command import main

sys.exit(main())
