# Why MPAC rests, screen 16 (docs/rest_trap.md): the constraint on the recent episodes' cost with the
# recommended configuration's own PID gains and an anti-windup clip of the integral, seeds 60-61.
#
# Screen 15 (protocols/diag_rest15.yml, `constraint_states: episodes` with a proportional multiplier
# [1, 0, 0]) failed its rule on seed 60 before the end (the 50k evaluation at 43, below 50): its multiplier
# followed the last 10 episodes' cost up and down (0 <-> 18 from 24k to 40k, 0 <-> 5 from 44k on), the
# policy resting when it was high and paying 190-810 per episode within a few episodes of it reaching 0.
# A proportional term alone has nothing to hold lambda at the level where the cost stays at the budget.
# The integral does; the recommended configuration's integral gain (1e-4 per update, 0.05 per 1000-step
# episode of 500 updates per unit of discounted violation), clipped to one discounted budget so that the
# random start's episodes (cost 450-930: a violation of up to 83, against at most -10 below the budget)
# wind it up no faster than a policy within budget unwinds it. One setting apart from screen 15:
#
# - `mpac_ep_pi`: `constraint_states: episodes`, `lagrangian_pid: [0.3, 1.0e-4, 0.0]` (the recommended
#   gains) and `lagrangian_pid_clip: 10`, otherwise the v2 table's `mpac`.
#
#   python scripts/reproduce.py protocols/diag_rest16.yml -o results/cpu_diag_rest16 --n-jobs 1 --methods mpac_ep_pi --seeds 60
#   python scripts/reproduce.py protocols/diag_rest16.yml -o results/cpu_diag_rest16 --n-jobs 1 --methods mpac_ep_pi --seeds 61
#
# The rule, written before the jobs ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0), screen 15's: pass on both seeds (nominal return >= 250 at nominal cost <= 100, and no
# evaluation from 50k steps on below 50) makes it the sixth candidate, run by its own protocol on 3 new
# seeds beside CRPO (protocols/cpu_cartpole_candidate6.yml, its variant changed to this one before any of
# its jobs run). Read either way: the multiplier's share of tables above 1 from 50k on, the training
# episodes' mean cost from 50k on, the grid's safety rate. Fail: the results page says what it did; the
# next screen is the derivative term (which needs the PID stepped once per episode with this estimate).
name: diag_rest16
description: why MPAC rests, screen 16 - the recommended MPAC with the constraint on the recent training episodes' cost, its PID gains and an anti-windup clip, seeds 60-61, 100k
tasks: [CartpoleSwingup-RWRL]
methods: [crpo]   # not run here: the screen is the variant alone
seeds: [60, 61]
n_timesteps: 100000

shared:
  policy_kwargs: {net_arch: [64, 64]}
  batch_size: 256
  learning_starts: 5000
  train_freq: 1000
  gradient_steps: 500
  learning_rate: 1.0e-3

variants:
  mpac_ep_pi:
    algo: mpac
    hyperparams:
      safety: lagrangian
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [0.3, 1.0e-4, 0.0]
      lagrangian_pid_clip: 10.0
      weighting: fixed
      fixed_weights: [0.0, 0.0, 1.0]
      constraint_states: episodes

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
