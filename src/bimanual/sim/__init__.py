"""The closed-loop simulation: scenario files, the compiled tick, the plant, results, live runs.

- :func:`bimanual.sim.scenario.load_scenario`: a scenario file, checked (``configs/paper.toml``).
- :func:`bimanual.sim.run.simulate`: one run to its outcome, a :class:`~.results.Results`.
- :class:`bimanual.sim.live.LiveSimulation`: the same loop fed one tick at a time (teleop).
- :mod:`bimanual.sim.overrides`: the default scenario file and ``KEY=VALUE`` overrides.
"""
