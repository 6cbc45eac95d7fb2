"""``python -m rewardc``: the same command line as the ``rewardc`` script."""

from rewardc.cli import main

main()
