"""The device map against hand-worked transforms, clipping counts and strict mode."""

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.operator import DeviceMap

RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def test_identity_by_default_with_the_falcon_workspace() -> None:
    dm = DeviceMap()
    p = np.array([[0.01, -0.02, 0.03]])
    root, n = dm.to_root(p)
    assert np.array_equal(root, p) and n == 0
    assert dm.workspace_half_m.tolist() == [0.05, 0.05, 0.05]


def test_scale_rotation_translation_hand_worked() -> None:
    dm = DeviceMap(scale=2.0, translation=[-0.3, -0.06, 0.12], rotation=RZ90)
    root, n = dm.to_root(np.array([[0.01, 0.02, 0.03], [0.0, 0.0, 0.0]]))
    # Rz(90) (0.01, 0.02, 0.03) = (-0.02, 0.01, 0.03); times 2, plus t
    assert root == pytest.approx(np.array([[-0.34, -0.04, 0.18], [-0.3, -0.06, 0.12]]), abs=1e-15)
    assert n == 0
    assert dm.linear == pytest.approx(2.0 * RZ90)


def test_clips_and_counts_samples_outside_the_workspace() -> None:
    dm = DeviceMap(translation=[1.0, 0.0, 0.0])
    p = np.array([[0.06, 0.0, 0.0], [0.0, -0.2, 0.07], [0.049, 0.0, 0.0]])
    root, n = dm.to_root(p)
    assert n == 2
    assert root == pytest.approx(np.array([[1.05, 0, 0], [1.0, -0.05, 0.05], [1.049, 0, 0]]))


def test_strict_mode_refuses_instead_of_clipping() -> None:
    dm = DeviceMap(strict=True)
    with pytest.raises(InputError, match=r"sample 1 .*outside the device workspace"):
        dm.to_root(np.array([[0.0, 0.0, 0.0], [0.0, 0.051, 0.0]]))


def test_from_mapping_builds_and_refuses_unknown_keys() -> None:
    dm = DeviceMap.from_mapping({"scale": 1.5, "translation": [0, 0, 1], "strict": True})
    assert dm.scale == 1.5 and dm.strict
    with pytest.raises(InputError, match=r"unknown key.*offset"):
        DeviceMap.from_mapping({"scale": 1.0, "offset": [0, 0, 0]})
    with pytest.raises(InputError, match="strict must be true or false"):
        DeviceMap.from_mapping({"strict": "yes"})


@pytest.mark.parametrize(
    "kw",
    [
        {"scale": 0.0},
        {"scale": float("nan")},
        {"translation": [0, 0]},
        {"rotation": np.diag([1.0, 1.0, -1.0])},
        {"rotation": 2 * np.eye(3)},
        {"workspace_half_m": [0.05, 0.0, 0.05]},
    ],
)
def test_refuses_bad_parameters(kw: dict[str, object]) -> None:
    with pytest.raises(InputError):
        DeviceMap(**kw)  # type: ignore[arg-type]
