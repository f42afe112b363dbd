# @package backend.gap
# The robot is not where it believes, nothing else: the strong preset's fixed localisation bias and drift.
# Stds are of values drawn once per backend.gap.seed; rates act per scan, beam or move.
name: strong_localisation
localisation_bias_m: 0.08       # m, std of the fixed localisation error
localisation_yaw_bias_deg: 0.7  # deg, std of the fixed yaw error
localisation_drift_m: 0.02      # m per move, random walk restarting each episode
