# Screen 2 of "why MPAC rests" (CartpoleSwingup-RWRL): as protocols/diag_rest.yml (the CPU table's
# shared settings, unconstrained, 15k steps, seeds 20-21), MPAC with the two options that address the
# objective trap (see docs/rest_trap.md):
#
#   python scripts/reproduce.py protocols/diag_rest2.yml -o results/cpu_diag_rest2 --n-jobs 2
#
#   mpac_percomp       e_step: per_component (MO-MPO: one KL-bounded E-step per component, mixed by phi)
#   mpac_norm          influence_normalize: true (influences divided by their sum, MacGlashan et al. 2022)
#   mpac_percomp_norm  both
name: diag_rest2
description: why MPAC rests, screen 2 - unconstrained MPAC with per-component E-steps and normalized influence
tasks: [CartpoleSwingup-RWRL]
methods: [mpo]   # the control again (the same seeds as screen 1: a check that a job is reproducible)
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
  mpac_percomp:
    algo: mpac
    hyperparams: {safety: null, e_step: per_component}
  mpac_norm:
    algo: mpac
    hyperparams: {safety: null, influence_normalize: true}
  mpac_percomp_norm:
    algo: mpac
    hyperparams: {safety: null, e_step: per_component, influence_normalize: true}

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
