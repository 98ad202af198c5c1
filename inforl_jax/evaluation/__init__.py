"""Interpretability evaluation of a trained run (paper section 4, figures 3-6).

    python -m inforl_jax.evaluate RUN_DIR [--episodes N] [--stochastic] [--video] ...
    results = inforl_jax.evaluate_run(RUN_DIR)   # the same numbers, as a dict

The parts: `plan` (which episodes), `episodes` (the rollout, per-episode numbers), `analysis`
(the summary numbers), `metrics` (their pure numpy definitions), `figures`, `video`, and `run`
(`evaluate_run`, which writes them); the command line is `inforl_jax/evaluate.py`.

Runs the policy with chosen codes and asks: does the code control what the agent does?

* continuous codes: c is swept over [-0.25, 1.25] in steps of 0.05 (31 values, the paper's
  grid; the prior is U(0, 1), so the ends show extrapolation), `--episodes` (10) per value.
* categorical codes: every category, `--episodes` (100) each.

The outcome of an episode is what the env declares (`envs_mjx.spec(name).outcome`):

  direction   movement direction, degrees from +x, start -> end position
  speed       forward speed, m/s: mean x velocity over the alive steps
              = (x_end - x_start) / (alive steps * dt)
  goal        the goal nearest the gripper at the last step
  metric      final value of one env metric (`--outcome-metric` picks one for any env)

All episodes of one evaluation (for directions also the paper's fig. 4 right schedule) run in ONE
jitted, vmapped rollout, so an evaluation compiles one program. Everything goes to
`RUN_DIR/eval/`: PNG figures and `evaluation.json`, holding every number behind them.

What each number in `evaluation.json` means (`summary`; `per_code` has the same per code):

  spearman              Spearman rank correlation between code and outcome over all episodes
                        with c in [0, 1] (the prior's support). +-1: the outcome is a monotone
                        function of c; ~0 (within ~2/sqrt(N)): no monotone relation, as for a
                        policy that ignores c. For directions it is computed on directions
                        unwrapped along the code axis (see `metrics.unwrap_directions`); its
                        sign is the sense of rotation. Not defined for categorical codes (null).
  spearman_code_means   the same on the per-code means (one point per code value).
  span                  outcome range covered by c in [0, 1]: max - min of the per-code means
                        (directions: the arc, degrees, of the unwrapped means; speed: m/s).
  coverage_deg          directions only: 360 minus the largest gap between the per-code mean
                        directions on the circle (c in [0, 1]): the smallest sector holding them,
                        so a fan that wraps past 360 counts once. Max for 21 evenly spread
                        directions: 360 * 20/21 = 343.
  spread_mean           mean over codes in [0, 1] of the per-code std of the outcome (episode to
                        episode variation at a fixed code; small = the code alone decides).
  mutual_information    I(code; outcome) in bits, binned: the code values in [0, 1] are cut into
                        `bins` (7: 3 grid values each) equal-frequency bins, the outcome into 7
                        equal-frequency bins (rank based; circular outcomes are opened at their
                        largest gap first); categorical codes and goals are used as they are.
                        `mi_bits` is the plug-in estimate, at most `entropy_code_bits` (log2 7 =
                        2.81 bits; log2 K for K categories) reached when the outcome determines
                        the code bin; `mi_normalized` = mi_bits / entropy_code_bits. The plug-in
                        estimate is biased upwards for few episodes per cell (~(B-1)^2/(2 N ln 2)
                        bits for independent variables, 0.12 bits at 210 episodes, 7x7 cells), so
                        `mi_bits_corrected` (Miller-Madow) and the chance level from 200
                        shuffles of the codes (`null_mi_bits_mean`, `null_mi_bits_p95`,
                        `p_value`, `mi_above_chance_bits`) are given too: a policy that ignores
                        the code has mi_above_chance ~ 0 and p_value well above 0.05.
  assignment_accuracy   categorical codes: fraction of episodes on the diagonal of the
                        code x outcome confusion matrix after the best one-to-one relabelling of
                        codes to goals (Hungarian algorithm), so arbitrary code names do not
                        matter: 1 = each code reaches its own goal; 1/K for an ignored code with
                        goals visited evenly, and the most frequent goal's share for a policy that
                        always goes to one goal. `assignment[k]` = goal matched to code k. For a
                        non-goal outcome the classes are the K quantiles of the outcome.
  success_rate          Fetch: fraction of episodes that end within 5 cm of a goal (any goal).
  end_position_mean     Fetch, per code: the mean grip position (m) at the episodes' last step
                        (every episode's is in `episodes`, drawn in end_positions.png with the
                        goals): where each code takes the gripper, at a goal or not.
  return_mean           mean undiscounted env return per episode (does every code still solve the
                        task?); `length_mean`: mean episode length in steps (healthy robots last
                        the whole episode).
  posterior_accuracy    Q'(s, a) accuracy on these episodes, over alive steps (categorical: argmax
                        right; continuous: 1 - |error|).
"""

from inforl_jax.evaluation.run import evaluate_run

__all__ = ["evaluate_run"]
