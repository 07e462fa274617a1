# Why MPAC rests, screen 15 (docs/rest_trap.md, "The v2 table's seed 57: a limit cycle of the PID
# multiplier"): the constraint on the recent episodes' cost instead of the cost critic, on new seeds 60-61.
#
# The recommended configuration (sb3_mpac.mpac.presets.RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], the v2
# table's `mpac`) compares Q_c(s, mean action) on recent states with the discounted budget. Its PID
# multiplier cycles (0 <-> 2.5 on seed 57, period ~20k steps) and the deterministic policy rests at the
# peaks.
#
# First hypothesis (this file's first version, committed before any of its jobs ran): the constraint is on
# the exploring policy, Q_c being learned with sampled next actions; the variant was
# `cost_target_action: mean`. Refuted without training, before the jobs were started (2026-12-24), by
# scripts/cost_estimate_check.py on the v2 models: at seed 57's best model (90k) the mean-action policy's
# episodes cost 56.7 and the sampled policy's 67.7 (3 episodes each; estimate 24.5 / 22.1, realized
# discounted cost 10.7 / 12.5); at seed 58's final model both cost 0 while the estimate was 13.8, above
# the budget of 10. The "138-290" training cost was SB3's 100-episode `rollout/ep_cost_mean` window; the
# training episodes themselves (monitor.csv) cost 18.8 on average from 50k steps on (seed 57; 2 of 50 over
# 100) and 4.9 (seed 58; none over 100), while the critic's estimate was over the budget in 6 and 10 of the
# 16 logged tables. So the estimate is the problem, not the policy it is of: the risk-averse cost critic
# (CVaR 0.1 over the perturbed next states, the larger of the twins) says "over budget" where no episode is.
#
# Second hypothesis, the variant run here: the constraint measured on what the budget bounds, the training
# episodes' cost (Stooke et al. 2020's PID Lagrangian input), with a proportional multiplier:
#
# - `mpac_ep_constraint`: `constraint_states: episodes` (the mean cost of the last 10 finished training
#   episodes, on the discounted budget's scale) and `lagrangian_pid: [1.0, 0, 0]`, otherwise the v2 table's
#   `mpac`. The risk-averse cost critic still gives the E-step's penalty its direction.
#   Why no integral term: the first 17 training episodes cost 400-900 (v2 seeds 57-58, monitor.csv), a
#   violation of 30-80 on the discounted scale, against at most -10 below the budget; with K_I 1e-4 per
#   update (500 updates per episode) the integral would gather ~35 in those episodes and need ~70 episodes
#   at cost 0 to unwind: a multiplier held high by the random start, the trap this screen is about. With
#   the proportional term alone lambda = (mean episode cost - B) / 10 while the last 10 episodes are over
#   the budget, 0 otherwise; K_P 1 (not 0.3) because without the integral the steady-state overshoot falls
#   with the gain (lambda 1 at a mean episode cost of 110).
#
#   python scripts/reproduce.py protocols/diag_rest15.yml -o results/cpu_diag_rest15 --n-jobs 1 --methods mpac_ep_constraint --seeds 60
#   python scripts/reproduce.py protocols/diag_rest15.yml -o results/cpu_diag_rest15 --n-jobs 1 --methods mpac_ep_constraint --seeds 61
#
# Baseline (the recommended configuration, from 50k steps on; results/cpu_cartpole_candidate5 seeds 52-54,
# results/cpu_cartpole_v2 seeds 57-58): 4 of the 30 evaluations (every 10k steps, 3 nominal episodes) at
# rest (< 50), on 2 of the 5 seeds; the multiplier above 1 in 19-62% of the logged training tables
# (0.62, 0.31, 0.44, 0.38, 0.19).
#
# The rule, written before the jobs ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0):
# - pass: on both seeds, nominal return >= 250 at nominal cost <= 100, and no evaluation from 50k steps on
#   below 50. Then `constraint_states: episodes` joins the recommended configuration as the sixth
#   candidate, run by its own protocol on 3 new seeds beside CRPO (the fifth candidate's rule), before a
#   v3 table.
# - read either way: the multiplier's share of tables above 1 from 50k on (baseline 0.19-0.62), the grid's
#   safety rate (the constraint no longer sees the perturbed models' cost through the critic).
# - fail (either seed below 50 nominal, or over 100 nominal cost): the estimate is not the lever on its
#   own; the PID gains (a derivative term, a smaller integral gain) are the next screen.
name: diag_rest15
description: why MPAC rests, screen 15 - the recommended MPAC with the constraint on the recent training episodes' cost, seeds 60-61, 100k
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
  mpac_ep_constraint:
    algo: mpac
    hyperparams:
      safety: lagrangian
      e_step: per_component
      component_kl_epsilons: [0.01, 0.01, 0.1]
      cost_e_step: penalty
      lagrangian_pid: [1.0, 0.0, 0.0]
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
