"""`python -m rewardc.studies.train`: the same as `rewardc train` (what `rewardc sweep` runs)."""

import sys

from .cli import main

sys.exit(main())
