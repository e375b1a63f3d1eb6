"""The grasp's palm-tilt metric: its kernel and its running form against numpy on a recording."""

from __future__ import annotations

import numpy as np

from bimanual.tick.step import N_COLUMNS, signal_slices


def test_palm_tilt_rms_is_numpys_chunk_by_chunk_too() -> None:
    from bimanual.metrics import descriptors, grasp

    try:
        rng = np.random.default_rng(3)
        data = rng.normal(size=(1001, N_COLUMNS))
        tilt = data[:, signal_slices()["palm_tilt_f"]][:, 0]
        rows = rng.random(1001) < 0.6
        want = float(np.sqrt(np.mean(tilt[rows] ** 2)))
        assert grasp.rms_follower_palm_tilt(data, rows, 1e-3) == want
        running = grasp.RmsFollowerPalmTilt(1e-3)
        for start in range(0, 1001, 97):
            running.add(data[start : start + 97], rows[start : start + 97])
        assert abs(running.value() - want) < 1e-12 * want
        assert grasp.NAME in {m.name for m in descriptors.added()}
    finally:
        descriptors.unregister(grasp.NAME)
