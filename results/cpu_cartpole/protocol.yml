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
seeds: [10, 11, 12, 13, 14]   # not the seeds the configuration was chosen on (0-2)
n_timesteps: 100000

# The configuration shared by every method (one network size and update ratio for all, as the paper
# does): the swing-up setting of scripts/learning_check.py (2 x 64 networks, batch 256, 5000 random
# steps, then phases of 1000 env steps each followed by 500 updates; the paper's learning rates, KL
# bounds, tau and gamma). Chosen on the learning check's seeds 0-2 (docs/learning_check in the
# repository), not on this table's seeds: MPO's nominal return at 100k steps 710, 792, 803 (SAC with
# the same settings: 624 mean), about 13 minutes per MPO job on one core. It is the only configuration
# tried at 100k steps; MPAC (its slowest method, about 2.5x MPO's update time) is estimated at about
# 25 minutes per job, inside the 30-minute budget.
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
