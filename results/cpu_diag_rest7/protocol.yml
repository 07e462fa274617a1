# Screen 7 of "why MPAC rests" (docs/rest_trap.md): the second candidate (protocols/cpu_cartpole_candidate2.yml:
# per-component E-steps with the task's KL bound 10x the shaping heads', the Lagrangian on recent
# states) fell back to the rest on seed 41 between 50k and 70k steps (272.6, 141.9, 0.0 at 50k / 60k /
# 70k) with the multiplier near 0 (0.002) and the cost estimate under the budget: the objective, not the
# constraint, took it there. Does it without the robust targets (hypothesis 2: moving states are
# valued by the worst of their perturbed successors, the rest by itself)? The same settings with
# robust=False, the same seed, to 70k steps; one seed: a lead.
#
#   python scripts/reproduce.py protocols/diag_rest7.yml -o results/cpu_diag_rest7 --n-jobs 1 --methods mpac_prefer_nonrobust
name: diag_rest7
description: why MPAC rests, screen 7 - the second candidate without robust targets, seed 41, 70k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it (not run here)
seeds: [41]
n_timesteps: 70000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_prefer_nonrobust:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      robust: false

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

report:
  reference: crpo
  reps: 2000
  seed: 0
