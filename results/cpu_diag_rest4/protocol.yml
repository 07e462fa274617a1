# Screen 4 of "why MPAC rests": which part of screen 3's candidate (per-component E-steps, the
# Lagrangian, the constraint on recent states) the Lagrangian run needs. As protocols/diag_rest3.yml
# (seeds 20-21, 25k steps), the Lagrangian on recent states with the paper's composite E-step:
#
#   python scripts/reproduce.py protocols/diag_rest4.yml -o results/cpu_diag_rest4 --n-jobs 2 --methods mpac_lag_recent
#
# (The scalar CRPO control is in the file for the report; it was not run here.)
name: diag_rest4
description: why MPAC rests, screen 4 - the Lagrangian on recent states with the composite E-step, 25k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it
seeds: [20, 21]
n_timesteps: 25000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_lag_recent:
    algo: mpac
    hyperparams: {safety: lagrangian, constraint_states: recent}

training:
  eval_freq: 5000
  eval_episodes: 3
  save_freq: -1
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 3
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: crpo
  reps: 200
  seed: 0
