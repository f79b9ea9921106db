"""Training, evaluation and experiments of the blind ANYmal C policies.

rl/           PPO, its storage, the runner, the training config and the CLI helpers
task/         the locomotion env, its velocity commands and the grounds it is run on
evaluation/   policy loading, rollouts, statistics, tables and plots
experiments/  the studies; each imports the three rooms above, never another experiment
"""

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIG_DIR = REPO / "training" / "configs"
