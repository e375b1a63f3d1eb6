"""The studies' defaults that the command line shows in its options (``tune``, ``duel``).

Kept apart from :mod:`~bimanual.experiments.tuning`, which imports Optuna, the sweep and the
statistics: building the command line's parser (every ``bimanual`` call, ``--help`` too)
reads these and nothing else.
"""

from __future__ import annotations

#: The training operators by default: the seeds `bimanual fuzzy calibrate` trains on.
TRAIN_OPERATORS = "human-1000..1009"
#: The held-out operators by default: the seeds the comparisons evaluate (disjoint).
TEST_OPERATORS = "human-1..20"
#: What a trial minimises by default: the follower's steady mean distance error [m].
OBJECTIVE_METRIC = "steady.mean_abs_distance_error_m"
#: The effort a trial may be penalised by, by default: the torque rate [N m/s].
EFFORT_METRIC = "steady.torque_rate_rms_nm_per_s"
