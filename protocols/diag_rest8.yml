# Screen 8 of "why MPAC rests" (docs/rest_trap.md): the second candidate (protocols/cpu_cartpole_candidate2.yml)
# left the rest and came back to it between 50k and 70k steps on seeds 40 and 41, with the task head's
# E-step KL bound 10x the two shaping heads' (component_kl_epsilons [0.01, 0.01, 0.1]). On the toy
# (tests/test_rest_trap_toy.py) a 10x preference freed 1 of 2 seeds and a 100x one (0.001 against 0.1)
# all 4. Does the 100x preference keep the cartpole swinging to 100k? One change from the second
# candidate (the shaping heads' bounds 0.001), new seeds 43-44 (none of the tables', screens' or
# candidates'), full length; a screen, not the table (its seeds are used while choosing).
#
# The rule, written before the jobs ran: the stronger preference is worth a full candidate protocol on
# new seeds if both seeds return >= 50 at 100k steps (3 nominal episodes) with cost <= 100 on at least
# one; it fails if either seed is below 50 at both 90k and 100k.
#
#   python scripts/reproduce.py protocols/diag_rest8.yml -o results/cpu_diag_rest8 --n-jobs 1 --methods mpac_prefer100
name: diag_rest8
description: why MPAC rests, screen 8 - the second candidate with a 100x task preference, seeds 43-44, 100k steps
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # the control: the scalar CRPO as the CPU table runs it
seeds: [43, 44]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_prefer100:
    algo: mpac
    hyperparams:
      safety: lagrangian
      constraint_states: recent
      e_step: per_component
      component_kl_epsilons: [0.001, 0.001, 0.1]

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
