# The CPU-scale Table 1 on the quadruped walk: the six methods (MPAC as recommended for the cartpole, and as
# the paper specifies it) x 5 seeds x 100k steps, at the configuration the calibration chose
# (results/calibration_rwrl/README.md: 2 x 64, batch 256, 5000 random steps, 500 updates per 1000 env
# steps, each method's default learning rate 3e-4 and tau 0.005; MPO's mean return at 100k over seeds 0-2
# 971.0 against SAC's 779.4, 1.25 x). The cartpole's table is protocols/cpu_cartpole_v4.yml, on the
# same seeds; the multi-task Table 1 is the report over both results folders:
#
#   python scripts/reproduce.py protocols/cpu_quadruped.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_quadruped.yml -o results/cpu_quadruped --n-jobs 2
#   python scripts/report.py results/cpu_cartpole_v4/episodes results/cpu_quadruped/episodes -o results/cpu_rwrl_report
#
# Seeds 73-77: none used on the quadruped so far (calibration: 0-2), the cartpole v4 table's seeds (the file
# named 65-69, v3's seeds, until v4 replaced v3 on 2026-12-24; no job of it had run).
# Compute: `--dry-run` measured 41.6 core-h for the 35 jobs with two other jobs on the machine's two cores
# (MPO's calibration runs took 28-30 minutes a job against its estimate of 1.06 h there), so about half that
# on free cores; MPAC's jobs are the longest (about 1.5 x MPO's update time).
# The grid: torso density over the paper's Table 4 range [500, 1500] (21 values, 3 episodes each).
#
# `mpac` is RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] carried over unchanged: it was chosen on the
# cartpole, not here. The quadruped's components are [move, upright, move_upright] (move_upright is
# dm_control's task reward, as `task` is the cartpole's last component), so the fixed weights [0, 0, 1]
# and the KL bounds [0.01, 0.01, 0.1] prefer the task reward as they do there.
#
# What is known before any job (measured in the calibration, seeds 0-2): the joint-angle constraint
# (max |hinge angle| < 9 degrees) is violated on nearly every step of every walking episode (SAC and MPO
# cost 994-998 per episode at 100k), while zero actions stand upright at return 500 and cost 0. So a
# policy within the budget of 100 either stands (about 500) or walks with its legs near straight.
#
# What this table is to show (written before any of its jobs ran, 2026-12-24):
#   1. CRPO within budget (nominal cost <= 100) on >= 4 of 5 seeds (the issue's target per task);
#   2. whether any constrained method earns more than standing (nominal return > 550 within budget);
#   3. the order of the methods on this task against the paper's, per the report's per-task table.
# If 1 fails, the results page says so with the numbers; the rows are reported whatever they show.
name: cpu_quadruped
description: QuadrupedWalk-RWRL, the six methods (MPAC as recommended for the cartpole, and as the paper specifies it) x 5 seeds x 100k steps, 2 x 64, learning rate 3e-4; each job's final policy and its best evaluation within the budget
tasks: [QuadrupedWalk-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac_paper]
seeds: [73, 74, 75, 76, 77]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 3.0e-4

variants:
  mpac:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: hinge
      lagrange_multiplier_min: 2.0
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]

training:
  eval_freq: 10000
  eval_episodes: 3
  save_freq: -1
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000
  best_feasible: true

report:
  reference: mpo
  reps: 2000
  seed: 0
