# The paper's experiment (its Table 2 and Table 4): the five RWRL tasks, all six methods, 5 seeds,
# 500k steps, plus the three MPAC ablations (1 seed each). Not run here (it wants GPUs or days of
# CPU): --dry-run prints its jobs and a compute estimate from the measured update speed.
#
#   python scripts/reproduce.py protocols/paper.yml --dry-run
#   python scripts/reproduce.py protocols/paper.yml -o results/paper --backend ray --address auto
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
name: paper
description: The paper's Table 2 on the five RWRL tasks, all six methods x 5 seeds x 500k steps, and the MPAC ablations
tasks: [CartpoleSwingup-RWRL, WalkerWalk-RWRL, WalkerRun-RWRL, QuadrupedWalk-RWRL, QuadrupedRun-RWRL]
methods: [mpo, crpo, dr, vdsafe, ramu, mpac]
seeds: 5
n_timesteps: 500000

# Table 2, shared by every method (the same 3 x 256 networks for all, App. D.3): batch 256,
# 10000 initial random steps, then phases of 3000 env steps each followed by as many updates
# (gradient_steps -1: one update per env step).
shared:
  policy_kwargs: {net_arch: [256, 256, 256]}
  batch_size: 256
  learning_starts: 10000
  train_freq: 3000
  gradient_steps: -1

variants:
  mpac_nonrobust:
    algo: mpac
    hyperparams: {robust: false}
    seeds: 1
  mpac_fixed:
    algo: mpac
    hyperparams: {weighting: fixed}
    seeds: 1
  mpac_cost_expectation:
    algo: mpac
    hyperparams: {cost_risk: expectation}
    seeds: 1

training:
  eval_freq: 10000      # Table 2: evaluation every 10k steps, 3 episodes; checkpoints every 50k
  eval_episodes: 3
  save_freq: 50000
  verbose: 1
  device: auto
  threads: 1

# Table 4 ranges, 21 levels (nominal included), 3 deterministic episodes each; budget B = 100.
evaluation:
  levels: 21
  episodes: 3
  cost_limit: 100
  eval_seed: 1000

report:
  reference: mpo
  reps: 2000
  seed: 0
