# MPO alone with protocols/cpu_cartpole.yml's settings, trained for 150k instead of 100k steps on the
# table's seeds: what MPO reaches at the nominal pole length with 50% more training than the 30-minute
# budget per job allows the table's slowest method (MPAC: 24-29 minutes of training at 100k steps, about
# 40 at 150k). Not used to choose anything. The first 100k steps of each run are those of the table's
# MPO job of the same seed (same seed, same settings, a constant learning rate), so the training
# evaluations at 10k-100k steps repeat the table's and the ones after show what the extra steps add.
#
#   python scripts/reproduce.py protocols/cpu_cartpole_mpo_150k.yml -o results/cpu_cartpole_mpo_150k
name: cpu_cartpole_mpo_150k
description: MPO on CartpoleSwingup-RWRL, the CPU table's settings and seeds, 150k steps
tasks: [CartpoleSwingup-RWRL]
methods: [mpo]
seeds: [10, 11, 12, 13, 14]
n_timesteps: 150000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500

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
  reference: mpo
  reps: 2000
  seed: 0
