"""`python training/campaign.py ...`: the thesis campaign (plan, train, evaluate, tables).

A launcher that keeps the command; the code is training/experiments/campaign/.
"""

import sys

from training.experiments.campaign.cli import main

if __name__ == "__main__":
    sys.exit(main())
