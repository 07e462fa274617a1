# Why MPAC rests, screen 15 (docs/rest_trap.md, "The v2 table's seed 57: a limit cycle of the PID
# multiplier"): the constraint on the policy that is evaluated, on new seeds 60-61.
#
# The recommended configuration (sb3_mpac.mpac.presets.RECOMMENDED_OPTIONS["CartpoleSwingup-RWRL"], the v2
# table's `mpac`) estimates the constraint as Q_c(s, mean action) on recent states, but Q_c is learned
# with sampled next actions: it is the exploring policy's cost-to-go (training episodes 138-290 cost,
# the deterministic policy's 33-64 on seed 57). Its PID multiplier cycles (0 <-> 2.5 on seed 57, period
# ~20k steps) and the deterministic policy rests at the peaks. Hypothesis: the constraint is on the wrong
# policy. One change:
#
# - `mpac_det_cost`: `cost_target_action: mean` (the cost head's TD target takes the target policy's mean
#   next action, so Q_c is the deterministic policy's cost-to-go), otherwise the v2 table's `mpac`.
#
#   python scripts/reproduce.py protocols/diag_rest15.yml -o results/cpu_diag_rest15 --n-jobs 1 --methods mpac_det_cost --seeds 60
#   python scripts/reproduce.py protocols/diag_rest15.yml -o results/cpu_diag_rest15 --n-jobs 1 --methods mpac_det_cost --seeds 61
#
# Baseline (the recommended configuration, from 50k steps on; results/cpu_cartpole_candidate5 seeds 52-54,
# results/cpu_cartpole_v2 seeds 57-58): 4 of the 30 evaluations (every 10k steps, 3 nominal episodes) at
# rest (< 50), on 2 of the 5 seeds; the multiplier above 1 in 19-62% of the logged training tables
# (0.62, 0.31, 0.44, 0.38, 0.19), the cost estimate's mean 8.4-10.3 against the discounted budget of 10.
#
# The rule, written before the jobs ran (2026-12-24; "nominal" = the final grid's mean return at pole
# length 1.0):
# - pass: on both seeds, nominal return >= 250 at nominal cost <= 100, and no evaluation from 50k steps on
#   below 50. Then `cost_target_action: mean` joins the recommended configuration as the sixth candidate,
#   run by its own protocol on 3 new seeds beside CRPO (the fifth candidate's rule), before a v3 table.
# - the mechanism is read either way: the multiplier's share of tables above 1 from 50k on (baseline
#   0.19-0.62) and the cost estimate against the deterministic policy's evaluation cost.
# - fail (either seed below 50 nominal, or over 100 nominal cost): the constraint's policy is not the
#   lever on its own; the PID gains (a derivative term, a smaller integral gain) are the next screen.
name: diag_rest15
description: why MPAC rests, screen 15 - the recommended MPAC with the cost critic of the deterministic policy, seeds 60-61, 100k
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
  mpac_det_cost:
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
      cost_target_action: mean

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
