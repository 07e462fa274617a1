# Screen 1 of "why MPAC rests" (CartpoleSwingup-RWRL): the CPU table's shared settings
# (protocols/cpu_cartpole_lr1e3.yml), every method unconstrained (safety: null) so that only the
# objective differs, 15k steps (5k random warm-up, then 5,000 updates), evaluated at 10k and 15k.
# Seeds 20-21: none of the table's (10-14), the selection's (0-5) or the final table's (30-34).
#
#   python scripts/reproduce.py protocols/diag_rest.yml -o results/cpu_diag_rest --n-jobs 2
#
# The number that separates the hypotheses: the deterministic return at 10k steps. In the committed
# lr-1e-3 table (before any cost mode: cost_mode_fraction 0 at 10k) every scalar run (MPO, CRPO, DR,
# RAMU: 20 runs) returned 17-149 there, every decomposed run (MPAC, VD-Safe, the 3 ablations: 13 runs)
# 0-3, whatever its weights (influence or equal) and targets (robust or not).
#   mpo              the scalar task reward (control)
#   mpac_free        MPAC as the paper configures it, without the constraint
#   mpac_task_only   MPAC's machinery (3 robust heads), all weight on the task head: Q_composite = Q_task
#   mpac_no_sc       equal weights on upright_control and task, none on smooth_centered
name: diag_rest
description: why MPAC rests, screen 1 - unconstrained MPO vs MPAC vs MPAC with fixed weights that drop components
tasks: [CartpoleSwingup-RWRL]
methods: [mpo]
seeds: [20, 21]
n_timesteps: 15000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_free:
    algo: mpac
    hyperparams: {safety: null}
  mpac_task_only:
    algo: mpac
    hyperparams: {safety: null, weighting: fixed, fixed_weights: [0.0, 0.0, 1.0]}
  mpac_no_sc:
    algo: mpac
    hyperparams: {safety: null, weighting: fixed, fixed_weights: [0.5, 0.0, 0.5]}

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
  reference: mpo
  reps: 200
  seed: 0
