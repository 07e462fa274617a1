# Screen 5 of "why MPAC rests" (CartpoleSwingup-RWRL): the late collapse. In the candidate protocol
# (protocols/cpu_cartpole_candidate.yml) the Lagrangian on recent states with the paper's composite
# E-step swung on seed 22 at 20k (142, cost 603), was pushed under the budget by the multiplier (21 at
# cost 0 at 30k) and then came to rest (1.5 at 40k, 0.3 at 50k, 0.06 at 60k) while its multiplier
# decayed (1.8 at 40k, 0.2 at 48k): once at rest the composite objective holds it there without any
# constraint pressure; the scalar CRPO on the same seed left the rest at 40k-50k (18 -> 270).
# Hypothesis: per-component E-steps (multi-objective MPO, each reward component its own KL-bounded
# E-step, so smooth_centered's preference for stillness cannot veto the task's) avoid the collapse.
# The number that separates: the return at 40k-50k on seed 22 (composite: at rest, < 5).
#
#   python scripts/reproduce.py protocols/diag_rest5.yml -o results/cpu_diag_rest5 --n-jobs 1 --methods mpac_pc_lag_recent
#
# Seed 22 (now a diagnostic seed, with the candidate's own run to compare); the confirmation table's
# seeds remain 30-34, untouched.
name: diag_rest5
description: why MPAC rests, screen 5 - per-component E-steps with the Lagrangian on recent states, seed 22, 50k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control, already run on seed 22 by the candidate protocol: run only the variant (--methods)
seeds: [22]
n_timesteps: 50000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_pc_lag_recent:
    algo: mpac
    hyperparams: {e_step: per_component, safety: lagrangian, constraint_states: recent}

training:
  eval_freq: 10000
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
