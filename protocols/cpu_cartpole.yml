# The paper's experiment at CPU scale: one task, all six methods, 5 seeds, 100k steps, plus the
# three MPAC ablations (1 seed each). Run it with
#
#   python scripts/reproduce.py protocols/cpu_cartpole.yml -o results/cpu_cartpole
#   python scripts/reproduce.py protocols/cpu_cartpole.yml --dry-run    # jobs and a compute estimate
#
# Format (sb3_mpac/protocol.py; only tasks, methods, seeds and n_timesteps are required):
#   name           results go to results/<name> unless -o is given
#   tasks          env ids (the RWRL tasks have the paper's Table 4 test ranges)
#   methods        Zoo algos: mpo crpo dr vdsafe ramu mpac; each starts from zoo_hyperparams/<algo>.yml
#   seeds          a number n (seeds 0..n-1) or a list of seeds
#   n_timesteps    environment steps of every training run
#   shared         hyperparameters given to every method (the Zoo's -params), YAML values
#   variants       extra named methods: {algo: <base algo>, hyperparams: {...}, seeds: ...}
#   training       Zoo flags: eval_freq, eval_episodes, save_freq (-1: none), verbose, device, threads
#   evaluation     the perturbed grid: levels, episodes, cost_limit, eval_seed, max_episode_steps,
#                  parameter + range (instead of Table 4's), device
#   report         reference (the method scores are normalized to), reps, seed (bootstrap)
name: cpu_cartpole
description: CartpoleSwingup-RWRL, all six methods x 5 seeds x 100k steps, 2 x 64 networks, and the MPAC ablations
tasks: [CartpoleSwingup-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac]
seeds: [10, 11, 12, 13, 14]   # not the seeds the configuration was chosen on (0-5)
n_timesteps: 100000

# The configuration shared by every method (one network size and update ratio for all, as the paper
# does): the swing-up setting of scripts/learning_check.py (2 x 64 networks, batch 256, 5000 random
# steps, then phases of 1000 env steps each followed by 500 updates; the paper's learning rates, KL
# bounds, tau and gamma), about 13-15 minutes per MPO job and 24-34 per MPAC job (training and
# evaluation) on one core. Chosen on other seeds than this table's: MPO reached 710, 792 and 803 on the
# learning check's seeds 0-2 (docs/learning_check in the repository); protocols/cpu_cartpole_selection.yml
# then compared it with four one-at-a-time changes on seeds 0-5 (mean 633 for this configuration, 677 with
# learning rate 1e-3), and protocols/cpu_cartpole_lr1e3.yml is this table with that learning rate.
shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500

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
