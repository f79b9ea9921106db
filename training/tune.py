"""`python training/tune.py ...`: the Ray Tune search of the GRU settings.

A launcher that keeps the command; the code is training/experiments/tune/search.py.
"""

import sys

from training.experiments.tune.search import main

if __name__ == "__main__":
    sys.exit(main())
