"""CSV replay and recording: round trip, resampling error, and one test per malformed case."""

from pathlib import Path

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.operator import BackAndForth, CsvReplay, HumanOperator, read_csv, record_csv


def test_round_trip_reproduces_the_source_within_resampling_error(tmp_path: Path) -> None:
    amplitude, period, rate = 0.04, 2.0, 200.0
    src = BackAndForth(amplitude=amplitude, period=period, duration=5.0)
    path = tmp_path / "rec.csv"
    n = record_csv(src, path, rate)
    assert n == 1001
    replay = CsvReplay(str(path))
    assert replay.duration_s == pytest.approx(5.0, abs=1e-12)
    t_samples, _ = replay.samples
    assert np.max(np.abs(replay.positions(t_samples) - src.positions(t_samples))) < 1e-12
    # between samples, linear interpolation errs by at most h^2/8 max|p''| (hand-worked bound)
    t = np.random.default_rng(0).uniform(0.0, 5.0, 5000)
    err = np.max(np.abs(replay.positions(t) - src.positions(t)))
    bound = (1 / rate) ** 2 / 8 * amplitude * (2 * np.pi / period) ** 2
    assert 0.2 * bound < err <= bound * (1 + 1e-6)


def test_round_trip_of_the_human_operator_at_the_control_rate(tmp_path: Path) -> None:
    src = HumanOperator(seed=2, duration=3.0)
    path = tmp_path / "human.csv"
    record_csv(src, path, 1000.0)
    t = np.linspace(0.0, 3.0, 777)
    # tremor at 12 Hz, 0.2 mm: h^2/8 (2 pi 12)^2 2e-4 ~ 1.4e-7 m; reaches are far smoother
    assert np.max(np.abs(CsvReplay(str(path)).positions(t) - src.positions(t))) < 2e-7


def test_replay_starts_at_the_first_sample_and_holds_the_ends(tmp_path: Path) -> None:
    path = tmp_path / "r.csv"
    path.write_text("t,x,y,z\n10.0,0,0,0\n10.5,0.01,0.02,0.03\n11.0,0.01,0.0,0.0\n")
    replay = CsvReplay(str(path))
    assert replay.duration_s == 1.0
    p = replay.positions(np.array([-1.0, 0.25, 0.5, 5.0]))
    assert p == pytest.approx(
        np.array([[0, 0, 0], [0.005, 0.01, 0.015], [0.01, 0.02, 0.03], [0.01, 0, 0]])
    )


def _refused(tmp_path: Path, text: str, line: int | None, words: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_csv(path)
    message = str(info.value)
    assert "\n" not in message
    where = f"{path}:{line}:" if line is not None else f"{path}:"
    assert message.startswith(where), message
    assert words in message, message


def test_refuses_header_missing_a_column(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y\n0,0,0\n1,0,0\n", 1, "missing z")


def test_refuses_header_with_an_extra_column(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z,w\n0,0,0,0,0\n1,0,0,0,0\n", 1, "extra 'w'")


def test_refuses_a_row_missing_a_cell(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n1,0,0\n", 3, "expected 4 columns")


def test_refuses_a_row_with_an_extra_cell(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0,9\n1,0,0,0\n", 2, "got 5")


def test_refuses_a_non_numeric_cell(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n1,0,abc,0\n", 3, "column 'y' is not a number")


def test_refuses_nan(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n1,nan,0,0\n", 3, "column 'x' is not finite")


def test_refuses_inf(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,inf\n1,0,0,0\n", 2, "column 'z' is not finite")


def test_refuses_a_repeated_time(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n0.5,0,0,0\n0.5,0,0,0\n", 4, "is not after")


def test_refuses_a_decreasing_time(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n0.5,0,0,0\n0.2,0,0,0\n", 4, "is not after")


def test_refuses_a_single_sample(tmp_path: Path) -> None:
    _refused(tmp_path, "t,x,y,z\n0,0,0,0\n", None, "at least two samples, got 1")


def test_refuses_an_empty_file(tmp_path: Path) -> None:
    _refused(tmp_path, "", 1, "empty file")


def test_strict_mode_refuses_a_sample_outside_the_workspace(tmp_path: Path) -> None:
    path = tmp_path / "wide.csv"
    path.write_text("t,x,y,z\n0,0,0,0\n1,0,0.07,0\n")
    half = np.full(3, 0.05)
    _, p = read_csv(path, workspace_half_m=half)  # lenient: left for the device map to clip
    assert p[1, 1] == 0.07
    with pytest.raises(InputError, match=rf"{path}:3: .*outside the device workspace"):
        read_csv(path, workspace_half_m=half, strict=True)
