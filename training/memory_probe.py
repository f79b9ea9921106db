"""`python training/memory_probe.py ...`: what the GRU state knows about the ground.

A launcher that keeps the command; the code is training/experiments/memory_probe.py.
"""

from training.experiments.memory_probe import main
from training.rl.config import run_cli

if __name__ == "__main__":
    run_cli(main, "memory_probe.py")
