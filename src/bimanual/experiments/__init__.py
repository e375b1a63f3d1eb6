"""The experiments: the paper's IK precision (Fig. 5), its controller comparison (Figs. 7-8)
repeated over seeded operators, paired comparisons of any variants, and the reproduction.

- :mod:`~bimanual.experiments.ik_precision`: the Fig. 5 experiment (``bimanual ik-check``).
- :mod:`~bimanual.experiments.comparison`: paired runs over operators, one
  :class:`~bimanual.experiments.comparison.RunSummary` per run.
- :mod:`~bimanual.experiments.variants`: ``bimanual compare``.
- :mod:`~bimanual.experiments.reproduction`: ``bimanual reproduce``, figures and report.
"""
