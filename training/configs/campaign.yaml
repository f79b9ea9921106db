# The thesis's comparisons on our stack (issue 7), in priority order. `python training/campaign.py`
# runs whatever is missing, one training job at a time, and can be stopped and continued.
#
# Every algorithm of an experiment gets the same step budget. 28 246 016 samples = 862 iterations
# x 256 envs x 128 steps: what the shipped PPO-RNN-Concat RR policy reached in 80 min here.
defaults:
  seeds: [0, 1, 2]
  steps: 28246016
  max_minutes: 120.0  # safety stop per run; the step budget is what normally ends a run
  # K robots per test condition, one 20 s episode each, from a zeroed GRU state (a trial's start).
  # 128: 32 left the FI 1.0 tracking error of one run at 0.20 or 0.30 m/s depending on a few
  # early falls; a run's evaluation costs ~2 min.
  eval_envs: 128
  test: ["0.0", "0.1", "0.5", "1.0", RR, RI]

experiments:
  - name: rr
    thesis_table: "4.6"
    train: RR
    algos: [ppo, ppo-rnn-hidden, ppo-rnn-concat]
  - name: fi0.1
    thesis_table: "4.3"
    train: "0.1"
    algos: [ppo, ppo-rnn-concat]
  - name: ri
    thesis_table: "4.7"
    train: RI
    algos: [ppo, ppo-rnn-concat]
  - name: mixed
    thesis_table: "4.8"
    train: "1.0"
    terrain: mixed
    # Rough ground halves the env's throughput: a smaller budget keeps a run near 80 min.
    steps: 14123008
    algos: [ppo, ppo-rnn-concat, ppo-sensor]
    test: [mixed, boxes, pyramid_slope, pyramid_slope_inv, random_rough]
  - name: rl2_ablation
    thesis_table: "RL² ablation"
    train: RR
    # ppo-rnn-concat-reset = PPO-RNN-Concat with the GRU state reset at every episode; the
    # carried-over runs are the same run directories as in the rr experiment.
    algos: [ppo-rnn-concat, ppo-rnn-concat-reset]
  - name: fi0.1_long
    thesis_table: "4.3"
    train: "0.1"
    # The thesis trained FI 0.1 for 250k timesteps against 100k in the other flat cases
    # (§4.1.2: "convergence took considerably longer"): the same 2.5x here, 70.6 M samples =
    # 2155 iterations. Each run resumes the fi0.1 run of its algorithm and seed from that run's
    # kept final checkpoint (results/campaign/<run>/final/) when there is one. Seeds 1-2 first:
    # their fi0.1 checkpoints are kept; seed 0's were lost, so those two train from the start.
    continues: fi0.1
    run_tag: long
    steps: 70615040
    max_minutes: 400.0  # 2155 iterations at up to 8 s on a busy 2-core machine
    # Not one of the issue's five experiments, and it costs more than ri and rl2_ablation
    # together, so it comes last.
    seeds: [1, 2, 0]
    algos: [ppo-rnn-concat, ppo]
  - name: mixed_long
    thesis_table: "4.8"
    train: "1.0"
    terrain: mixed
    # The mixed runs' learning curves were still rising at 14.1 M samples, and the thesis trained
    # its rough-terrain policies ten times longer than its flat ones (our mixed budget is half our
    # flat one). The same comparison at twice the budget, the flat RR one: 28.2 M samples =
    # 862 iterations, ~80 min a run here. The mixed runs kept no final checkpoint, so these
    # train from the start (a continued run equals one started with the larger budget).
    continues: mixed
    run_tag: long
    # Kept (~1 MB a run), so that a later experiment can go on towards the thesis's budget, and
    # the policies can be evaluated again, without 80 min of training each.
    keep_final: true
    steps: 28246016
    max_minutes: 200.0
    test: [mixed, boxes, pyramid_slope, pyramid_slope_inv, random_rough]
    # PPO first: one finished pair (PPO vs Sensor, then vs Concat) says more than two unpaired runs.
    algos: [ppo, ppo-sensor, ppo-rnn-concat]
  # ---- v2 (issue "adaptation that works"): does memory beat a memoryless policy once the critic
  # sees the ground and a supervised estimator pushes the memory to identify it? Both algorithms
  # get the same asymmetric critic, estimator head and learned actuator net, the thesis reward
  # and the shipped policy's budget. Concat first: its seed 0 is the candidate default policy.
  - name: v2_rr
    thesis_table: "4.6"
    train: RR
    actuator: learned
    run_tag: v2
    keep_final: true
    max_minutes: 240.0  # the actuator net costs ~1/3 of the env's throughput on 2 cores
    config:
      model: {asymmetric_critic: true, estimator: true}
    algos: [ppo-rnn-concat, ppo]
  - name: v2_rr_45d
    thesis_table: "4.6"
    train: RR
    actuator: learned
    run_tag: v2_45d
    keep_final: true
    max_minutes: 240.0
    config:
      model: {asymmetric_critic: true, estimator: true}
      env: {observation: no_lin_vel}
    algos: [ppo-rnn-concat, ppo]
  # Not the thesis's reward (docs/DECISIONS.md V9): v2 plus a stance-foot slip penalty and a
  # base-height term, in their own experiment so that "what helped" stays answerable.
  - name: v2_rr_gait
    thesis_table: "4.6"
    train: RR
    actuator: learned
    run_tag: v2_gait
    keep_final: true
    max_minutes: 240.0
    seeds: [0, 1, 2]
    config:
      model: {asymmetric_critic: true, estimator: true}
      env: {reward_weights: {feet_slide: -0.25, base_height_l2: -10.0}}  # -50 failed: V9
      # -10 without it: 0.64-0.78 falls at iterations 300-420 (V9); a fall now costs 2, about
      # 4.5 s of perfect tracking, so a clipped 0 per step alive beats falling
      runner: {termination_penalty: -2.0}
    algos: [ppo-rnn-concat, ppo]
  # v2_rr_gait trained from scratch fell in 30-50 % of its training episodes (V9). The same terms
  # as a fine-tune of the finished v2 runs instead: a policy that already walks (RR error 0.16)
  # is pushed up and off its sliding feet, with a fresh optimizer and full penalties from the
  # start (the v2 run's penalty curriculum is over), and 9.8 M more samples (300 iterations).
  - name: v2_rr_gait_ft
    thesis_table: "4.6"
    train: RR
    actuator: learned
    fine_tunes: v2_rr
    run_tag: v2_gait_ft
    keep_final: true
    steps: 9830400
    max_minutes: 150.0
    config:
      model: {asymmetric_critic: true, estimator: true}
      env: {reward_weights: {feet_slide: -0.25, base_height_l2: -10.0}}
      runner: {termination_penalty: -2.0, penalty_scale_start: 1.0}
    algos: [ppo-rnn-concat, ppo]
  # The gait fine-tune met the height target but its stance feet still slide 0.12 m/s per foot on
  # FI 1.0 (target 0.05). RR's ground is mostly slippery (mean coefficient 1/3), where sliding
  # cannot be helped, so a uniform slip weight mostly punishes the unavoidable. This adds the
  # grip-scaled slip term (V11: slip x mu, five times the penalty on mu 1.0, 1.4 times on 0.1)
  # as a second fine-tune of the gait fine-tune, 300 more iterations.
  - name: v2_rr_slip_ft
    thesis_table: "4.6"
    train: RR
    actuator: learned
    fine_tunes: v2_rr_gait_ft
    run_tag: v2_slip_ft
    keep_final: true
    steps: 9830400
    max_minutes: 150.0
    config:
      model: {asymmetric_critic: true, estimator: true}
      env: {reward_weights: {feet_slide: -0.25, feet_slide_grip: -1.0, base_height_l2: -10.0}}
      runner: {termination_penalty: -2.0, penalty_scale_start: 1.0}
    algos: [ppo-rnn-concat, ppo]
  # Both fine-tunes above walk on three legs part of the time: on FI 1.0, LF is down 28 % (gait)
  # and 14 % (slip) of the time against ~50 % for the other feet, and in the default slip test the
  # shipped policy holds LF up for all 30 s (V12). The slip terms are paid per stance foot, so a
  # held-up leg pays. This fine-tunes the v2 runs again with every gait term and a penalty per
  # foot in the air for longer than 1 s (a swing lasts ~0.3 s).
  - name: v2_rr_gait4_ft
    thesis_table: "4.6"
    train: RR
    actuator: learned
    fine_tunes: v2_rr
    run_tag: v2_gait4_ft
    keep_final: true
    steps: 9830400
    max_minutes: 150.0
    config:
      model: {asymmetric_critic: true, estimator: true}
      env:
        reward_weights:
          feet_slide: -0.25
          feet_slide_grip: -1.0
          base_height_l2: -10.0
          feet_held_up: -1.0
      runner: {termination_penalty: -2.0, penalty_scale_start: 1.0}
    algos: [ppo-rnn-concat, ppo]
  # The held-up penalty cut the three-legged robots on RR from 56 % to 19 %, but LF still taps
  # the ground (down 0.14 of the time against 0.34-0.47): a foot that touches down once a second
  # escapes a 1 s limit (V12). This adds the variance over the feet of each foot's recent share of
  # time on the ground (0 for a trot or a stand, 0.047 for one leg held up), weight -20: ~0.9 per
  # second for a held leg, ~0.2 for the tapping LF.
  - name: v2_rr_balance_ft
    thesis_table: "4.6"
    train: RR
    actuator: learned
    fine_tunes: v2_rr
    run_tag: v2_balance_ft
    keep_final: true
    steps: 9830400
    max_minutes: 150.0
    config:
      model: {asymmetric_critic: true, estimator: true}
      env:
        reward_weights:
          feet_slide: -0.25
          feet_slide_grip: -1.0
          base_height_l2: -10.0
          feet_held_up: -1.0
          feet_stance_balance: -20.0
      runner: {termination_penalty: -2.0, penalty_scale_start: 1.0}
    algos: [ppo-rnn-concat, ppo]
