"""What a run's recording measures: tracking, effort, the ball, each metric once.

- :mod:`~bimanual.metrics.descriptors`: each metric described once (key, unit, formula,
  windows, caption, kernel), the registry every consumer derives its keys from.
- :mod:`~bimanual.metrics.offline`: the metrics of a whole recording (``summary.json``).
- :mod:`~bimanual.metrics.running`: the same metrics, accumulated chunk by chunk as a
  streamed run goes (the recording need not fit in memory).
- :mod:`~bimanual.metrics.window`: the compiled window statistics both of them use.
- :mod:`~bimanual.metrics.grasp`: the grasp's palm tilt, an added metric registered here
  (imported below, before any consumer lists the registry's names).
"""

from bimanual.metrics import grasp as grasp
