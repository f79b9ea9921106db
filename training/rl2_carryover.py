"""`python training/rl2_carryover.py ...`: what RL² carry-over gains on later episodes.

A launcher that keeps the command; the code is training/experiments/rl2_carryover.py.
"""

from training.experiments.rl2_carryover import main
from training.rl.config import run_cli

if __name__ == "__main__":
    run_cli(main, "rl2_carryover.py")
