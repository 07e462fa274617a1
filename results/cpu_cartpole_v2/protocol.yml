# The CPU-scale Table 1 on the cartpole swing-up, second version: `mpac` is now the configuration
# recommended for this task (sb3_mpac.mpac.presets.RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], the fifth
# candidate of docs/rest_trap.md, which passed its rule on seeds 52-54), and `mpac_paper` is MPAC as the
# paper specifies it (the first table's `mpac` row). Everything else is protocols/cpu_cartpole_lr1e3.yml's
# (2 x 64, learning rate 1e-3, 100k steps, 500 updates per 1000 steps, the 21-value grid), on 5 new seeds.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_v2.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_v2.yml -o results/cpu_cartpole_v2 --n-jobs 2
#
# Seeds 55-59: none of the seeds used so far (0-24, 30-34, 40-54), so none used while choosing.
#
# What this table is to show (the targets, written before any of its jobs ran, 2026-12-22):
#   1. at the nominal pole length, `mpac`'s mean return over seeds 55-59 >= 1.3 x `crpo`'s, `mpac`'s
#      cost <= 100 on >= 4 of the 5 seeds, and no `mpac` seed below 50 (at rest);
#   2. over the grid (Table 1's IQM, normalized to MPO): `mpac`'s safety rate >= `crpo`'s, and its
#      normalized reward >= 1.3 x `crpo`'s;
#   3. the ablations (3 seeds each, 55-57) say which part of the recommended MPAC carries what it earns:
#      its robust targets (`mpac_nonrobust`), its risk-averse cost critic (`mpac_cost_expectation`),
#      and the policy step on the task component against the paper's influence weights
#      (`mpac_influence`: the same configuration with weighting "influence").
# If 1 or 2 fails, the results page says so with the numbers, beside the paper's row and `mpac_paper`.
name: cpu_cartpole_v2
description: CartpoleSwingup-RWRL, the six methods (MPAC as recommended, and as the paper specifies it) x 5 seeds x 100k steps, 2 x 64, learning rate 1e-3, and three ablations of the recommended MPAC
tasks: [CartpoleSwingup-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac_paper]
seeds: [55, 56, 57, 58, 59]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

# `mpac` repeats RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"] (tests/test_presets.py checks they agree)
variants:
  mpac:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
  mpac_nonrobust:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
      robust: false
    seeds: [55, 56, 57]
  mpac_cost_expectation:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
      cost_risk: expectation
    seeds: [55, 56, 57]
  mpac_influence:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      weighting: influence
    seeds: [55, 56, 57]

training:
  eval_freq: 10000      # the Zoo's evaluation during training (3 nominal episodes), Table 2
  eval_episodes: 3
  save_freq: -1         # no checkpoints: the final model is what is evaluated
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: mpo
  reps: 2000
  seed: 0
