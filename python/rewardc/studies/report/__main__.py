"""`python -m rewardc.studies.report`: the same as `rewardc report`."""

import sys

from . import main

sys.exit(main())
