# The CPU-scale Table 1 on the cartpole swing-up, third version: protocols/cpu_cartpole_v2.yml (the six
# methods with `mpac` = RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], `mpac_paper` = MPAC as the paper
# specifies it, three ablations of `mpac`) on 5 new seeds, with every job evaluated twice on the grid: its
# final policy (the method's rows, the paper's protocol) and its best training evaluation within the budget
# (`evaluation.best_feasible`, the method `<label>_selected`; docs/rest_trap.md, "A final policy chosen by
# its constrained evaluations"). The v2 table stays as it ran (MPAC, CRPO on 55-59, MPO on 55).
#
#   python scripts/reproduce.py protocols/cpu_cartpole_v3.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_v3.yml -o results/cpu_cartpole_v3 --n-jobs 2
#
# Seeds 65-69: none of the seeds used so far (0-24, 30-34, 40-64), so none used while choosing.
#
# What this table is to show (the targets, written before any of its jobs ran, 2026-12-24). The rows they
# compare: the `_selected` rows if protocols/cpu_cartpole_candidate6.yml passes its rule, else the final
# rows (the decision is that file's, made before this table's results are read); both are reported.
#   1. at the nominal pole length, MPAC's mean return over seeds 65-69 >= 1.3 x CRPO's, MPAC's cost <= 100
#      on >= 4 of the 5 seeds, and no MPAC seed below 50 (at rest);
#   2. over the grid (Table 1's IQM, normalized to MPO): MPAC's safety rate >= CRPO's, and its normalized
#      reward >= 1.3 x CRPO's;
#   3. the ablations (3 seeds each, 65-67) say which part of the recommended MPAC carries what it earns:
#      its robust targets (`mpac_nonrobust`), its risk-averse cost critic (`mpac_cost_expectation`), and the
#      policy step on the task component against the paper's influence weights (`mpac_influence`).
# If 1 or 2 fails, the results page says so with the numbers, beside the paper's row and `mpac_paper`.
name: cpu_cartpole_v3
description: CartpoleSwingup-RWRL, the six methods (MPAC as recommended, and as the paper specifies it) x 5 seeds x 100k steps, 2 x 64, learning rate 1e-3, three ablations; each job's final policy and its best evaluation within the budget
tasks: [CartpoleSwingup-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac_paper]
seeds: [65, 66, 67, 68, 69]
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
    seeds: [65, 66, 67]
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
    seeds: [65, 66, 67]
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
    seeds: [65, 66, 67]

training:
  eval_freq: 10000      # the Zoo's evaluation during training (3 nominal episodes), Table 2
  eval_episodes: 3
  save_freq: -1         # no checkpoints: the final model and best_feasible_model.zip are evaluated
  verbose: 1
  device: cpu
  threads: 1

evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000
  best_feasible: true   # each job's best evaluation within the budget too, as <label>_selected

report:
  reference: mpo
  reps: 2000
  seed: 0
