"""``python -m rewardc.bench``: see :mod:`rewardc.bench`."""

from rewardc.bench import main

main()
