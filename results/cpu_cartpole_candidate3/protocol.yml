# The third rest-trap candidate of docs/rest_trap.md at the CPU table's full length, before it may
# become MPAC's recommended configuration: the second candidate (per-component E-steps with the task
# head's KL bound 10x the shaping heads', component_kl_epsilons [0.01, 0.01, 0.1]; the Lagrangian on the
# newest transitions) plus the two changes screens 8 and 9 chose on seed 43:
# - cost_e_step "penalty": each reward head ranks its sampled actions by Q_i - lambda Q_c, so the cost's
#   pull scales with lambda and the cost-Q (screen 8; the per-component form of constrained MPO's
#   Lagrangian E-step, Dulac-Arnold et al. 2021), instead of a KL-bounded cost E-step of weight
#   lambda / (1 + lambda) whatever the size of the cost-Q differences;
# - lagrangian_pid [1.0, 1e-4, 0.0]: the PID Lagrangian (Stooke et al. 2020), whose proportional term is
#   gone once the estimate is under the budget, where Adam's multiplier (a pure integral controller) held
#   screen 8's policy back and it fell (screen 9: 146 mean grid return at cost 34 where screen 8 gave 59).
# The paper's influence weights, robust targets and risk measures otherwise.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate3.yml --dry-run
#   python scripts/reproduce.py protocols/cpu_cartpole_candidate3.yml -o results/cpu_cartpole_candidate3 --n-jobs 2
#
# Seeds 45-47: none of the CPU tables' (10-14), the selection's (0-5), the screens' (20-21, 43), the
# first candidate's (22-24), the confirmation table's (30-34) or the second candidate's (40-42). The
# scalar CRPO runs beside it at the same settings.
#
# The rule, written before any of these jobs ran (the second candidate's): the candidate becomes MPAC's
# recommended configuration (the label `mpac` of the next CPU table; the paper's keeps `mpac_paper`) if,
# at the nominal pole length on seeds 45-47 (the decision waits for all three), (a) its mean return is
# at least 1.3 x CRPO's on the same seeds, (b) its episode cost is <= 100 on at least 2 of the 3 seeds
# and (c) no seed returns below 50 (at rest). Otherwise MPAC's defaults stay the paper's, and the
# results page says what it did. (Any seed that fails (c) decides it early.) "Nominal return" is the
# final grid's mean return at the nominal pole length (1.0), as in the CPU tables' report.
name: cpu_cartpole_candidate3
description: MPAC with the task preference, the per-component penalty E-step and the PID Lagrangian on recent states vs CRPO, 100k steps, seeds 45-47
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]
seeds: [45, 46, 47]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_pid:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [1.0, 1.0e-4, 0.0]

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
