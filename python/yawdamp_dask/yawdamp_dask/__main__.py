import sys

from .cli import main

# Guarded: LocalCluster's worker processes (multiprocessing "spawn") import the main module again.
if __name__ == "__main__":
    sys.exit(main())
