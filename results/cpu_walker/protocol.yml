# The second task for the recommended MPAC: WalkerWalk-RWRL, MPO / CRPO / MPAC (as recommended, the task
# component preferred) and MPAC as the paper specifies it, 3 seeds x 100k steps. It asks whether what MPAC
# earns within the budget on the cartpole (protocols/cpu_cartpole_candidate7.yml, cpu_cartpole_v4.yml) is
# a cartpole trick.
#
#   python scripts/reproduce.py protocols/cpu_walker.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_walker.yml -o results/cpu_walker --n-jobs 2
#
# The configuration: the walker calibration's best at 100k (results/calibration_rwrl/README.md): 2 x 64,
# batch 256, 5000 random steps, 500 updates per 1000 env steps, learning rate 3e-4, tau 0.005, and the
# M-step's KL bounds on each action dimension (`kl_per_dim_total: false`, as Acme's MPO), for every method.
# That MPO reached 297.1 at 100k over seeds 0-2, 0.87 x SAC's 341.3: below the calibration's target of
# 0.9 x, so the walker walk is not in the CPU Table 1 (no MPO configuration tried reached 0.9 x at 100k or
# 200k). This file is the comparison between the constrained methods at the closest configuration, read
# with that caveat; the unconstrained MPO's episode costs at 100k there were 127-187, so the budget of 100
# binds.
#
# `mpac` is RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] translated to the walker's components
# [task, upright, stand] (the cartpole's are [upright_control, smooth_centered, task]): the task component,
# dm_control's reward, is first here, so the fixed weights are [1, 0, 0] and the per-component KL bounds
# [0.1, 0.01, 0.01]; the rest is unchanged. It was chosen on the cartpole, not here.
#
# Seeds 78-80: none used so far (0-24, 30-34, 40-77), none on the walker's table (calibration: 0-2).
#
# What this file is to show (written 2026-12-24, before any of its jobs ran; the issue's target):
#   1. MPAC's mean nominal return (final policy, torso length 0.3) over seeds 78-80 >= CRPO's;
#   2. MPAC's nominal cost <= 100 on >= 2 of the 3 seeds.
# Reported beside them whatever they show: the `_selected` rows, MPO's cost (does the budget bind), the
# grid (torso length, Table 4 range [0.1, 0.5], 21 values, 3 episodes) and `mpac_paper`.
name: cpu_walker
description: WalkerWalk-RWRL, MPO / CRPO / MPAC (as recommended, task component preferred) / MPAC (paper) x 3 seeds x 100k steps, 2 x 64, learning rate 3e-4, KL bounds per action dimension; each job's final policy and its best evaluation within the budget
tasks: [WalkerWalk-RWRL]
methods: [mpo, crpo, mpac_paper]
seeds: [78, 79, 80]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 3.0e-4
  kl_per_dim_total: false

variants:
  mpac:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.1, 0.01, 0.01]
      cost_e_step: hinge
      lagrange_multiplier_min: 2.0
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [1.0, 0.0, 0.0]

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
