"""python -m sim: see sim/cli.py."""

import sys

from sim.cli import main

if __name__ == "__main__":  # not when a sweep's spawned worker imports this module
    sys.exit(main())
