# The thesis's evaluation tables (total reward per episode, mean ± 95 % CI over 10 seeds, each
# seed trained on an RTX 4090 with 4096 envs), transcribed from ../shared/seed/ for side-by-side
# comparison in docs/results/. '*' in the thesis (equivalent to the best) is not transcribed.
# Keys: thesis table -> algorithm -> test condition -> [mean, ci95].
#
# Wall-clock per seed as the thesis states it for each table (§4.1-4.2). FI 0.1 trained for
# 250k timesteps instead of the 100k of the other flat cases ("convergence took considerably
# longer"), the mixed terrain for up to 1M.
minutes_per_seed: {"4.3": 120, "4.6": 40, "4.7": 40, "4.8": 960}
"4.3":  # train FI 0.1
  ppo:            {"0.0": [0.05, 0.22], "0.1": [7.03, 1.06], "0.5": [3.52, 0.60], "1.0": [2.08, 0.53], RR: [2.93, 0.48], RI: [2.88, 0.50]}
  ppo-rnn-concat: {"0.0": [0.65, 0.53], "0.1": [22.33, 0.22], "0.5": [4.38, 1.73], "1.0": [1.90, 1.44], RR: [4.26, 1.43], RI: [3.71, 1.47]}
  ppo-rnn-hidden: {"0.0": [1.50, 0.28], "0.1": [6.03, 0.82], "0.5": [5.54, 1.04], "1.0": [5.35, 0.96], RR: [5.34, 0.96], RI: [5.29, 0.96]}
"4.6":  # train RR
  ppo:            {"0.0": [-0.60, 0.22], "0.1": [6.27, 2.12], "0.5": [15.40, 5.36], "1.0": [14.48, 4.84], RR: [14.55, 5.22], RI: [14.41, 5.23]}
  ppo-rnn-concat: {"0.0": [-0.86, 0.41], "0.1": [16.10, 1.51], "0.5": [25.07, 0.21], "1.0": [24.24, 0.42], RR: [24.56, 0.19], RI: [24.57, 0.21]}
  ppo-rnn-hidden: {"0.0": [-0.61, 0.20], "0.1": [6.93, 2.44], "0.5": [16.36, 4.44], "1.0": [13.45, 4.27], RR: [14.86, 4.26], RI: [14.68, 4.38]}
"4.7":  # train RI
  ppo:            {"0.0": [-0.59, 0.15], "0.1": [13.12, 1.75], "0.5": [23.78, 0.72], "1.0": [22.70, 1.11], RR: [23.15, 0.87], RI: [23.08, 0.84]}
  ppo-rnn-concat: {"0.0": [-1.33, 0.65], "0.1": [16.40, 1.26], "0.5": [25.04, 0.21], "1.0": [24.53, 0.29], RR: [24.55, 0.23], RI: [24.60, 0.23]}
  ppo-rnn-hidden: {"0.0": [-0.02, 0.16], "0.1": [14.38, 1.49], "0.5": [24.15, 0.53], "1.0": [22.94, 0.91], RR: [23.51, 0.59], RI: [23.47, 0.59]}
"4.8":  # train on rough terrain
  ppo:            {mixed: [16.14, 1.60], boxes: [5.73, 0.63], pyramid_slope: [18.54, 1.30], pyramid_slope_inv: [18.31, 1.25], random_rough: [12.23, 1.96]}
  ppo-rnn-concat: {mixed: [18.61, 0.90], boxes: [7.35, 0.17], pyramid_slope: [21.51, 0.55], pyramid_slope_inv: [21.23, 0.59], random_rough: [14.85, 1.05]}
  ppo-sensor:     {mixed: [20.09, 2.96], boxes: [8.96, 1.62], pyramid_slope: [22.03, 2.54], pyramid_slope_inv: [21.97, 2.67], random_rough: [16.74, 3.24]}
