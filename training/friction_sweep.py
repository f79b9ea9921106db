"""`python training/friction_sweep.py ...`: returns over a grid of constant friction coefficients.

A launcher that keeps the command; the code is training/experiments/friction_sweep.py.
"""

from training.experiments.friction_sweep import main
from training.rl.config import run_cli

if __name__ == "__main__":
    run_cli(main, "friction_sweep.py")
