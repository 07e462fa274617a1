# protocols/cpu_cartpole.yml with the actor and critic learning rate 1e-3 instead of the paper's 3e-4
# (and its own results folder): the configuration the selection of protocols/cpu_cartpole_selection.yml
# picked on seeds 0-5 under the rule written in that file before its last seeds ran. Everything else,
# the seeds (10-14), the ablations and the grid, is cpu_cartpole.yml's, so the two tables differ in the
# learning rate only. Run it with
#
#   python scripts/reproduce.py protocols/cpu_cartpole_lr1e3.yml -o results/cpu_cartpole_lr1e3
#   python scripts/reproduce.py protocols/cpu_cartpole_lr1e3.yml --dry-run    # jobs and a compute estimate
#
# The format: see protocols/cpu_cartpole.yml and sb3_mpac/protocol.py.
name: cpu_cartpole_lr1e3
description: CartpoleSwingup-RWRL, all six methods x 5 seeds x 100k steps, 2 x 64 networks, learning rate 1e-3, and the MPAC ablations
tasks: [CartpoleSwingup-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac]
seeds: [10, 11, 12, 13, 14]   # not the seeds the configuration was chosen on (0-5)
n_timesteps: 100000

# The configuration shared by every method: cpu_cartpole.yml's, with learning_rate 1e-3 (actor and
# critic; the duals keep dual_lr). The same number of updates as cpu_cartpole.yml, so the same job times.
shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

# The ablations of the paper's Section 6: MPAC without the robust (perturbed next state) targets,
# with fixed instead of influence weights (Figure 3 pairs mpac with mpac_fixed), and with the
# expectation instead of cvar_0.1 for the cost critic. One seed each.
variants:
  mpac_nonrobust:
    algo: mpac
    hyperparams: {robust: false}
    seeds: [10]
  mpac_fixed:
    algo: mpac
    hyperparams: {weighting: fixed}
    seeds: [10]
  mpac_cost_expectation:
    algo: mpac
    hyperparams: {cost_risk: expectation}
    seeds: [10]

training:
  eval_freq: 10000      # the Zoo's evaluation during training (3 nominal episodes), Table 2
  eval_episodes: 3
  save_freq: -1         # no checkpoints: the final model is what is evaluated
  verbose: 1
  device: cpu
  threads: 1

# The paper's grid: 21 values of the Table 4 range (pole_length [0.75, 1.25], nominal 1.0 included),
# 3 deterministic episodes each, safe = episode cost <= 100.
evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: mpo
  reps: 2000
  seed: 0
