"""The page's robot scene: its kinematics against our FK, its meshes converted once.

The scene's tree is read from icub-models' URDF by our own reader (``bimanual.scene.urdf``);
the reference is the project's FK (``bimanual.robot``, the v1 DH tables), which
``tests/robot/test_robot_urdf.py`` checks against the same URDF through Pinocchio. The page
composes the same tree in three.js; ``tests/teleop/test_page_e2e.py`` checks its hands too.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.robot import icub_arm
from bimanual.scene import arm_joints, hand_frame, link_poses, load_scene
from bimanual.scene.meshes import glb_name, resolve
from bimanual.scene.model import DRAWN_FROM, model_files, upper_body

N_CONFIGS = 200
POSITION_TOL = 1e-3  # m: the criterion for the mesh's hand frame against our FK
ANGLE_TOL = 0.05  # deg


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return load_scene()  # the user's cache: converted once per machine, then reused


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    cos = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


@pytest.mark.parametrize("side", ["left", "right"])
def test_scene_hand_frame_matches_our_fk(scene, side: str) -> None:  # type: ignore[no-untyped-def]
    arm = icub_arm(side, "1")
    rng = np.random.default_rng(18 + len(side))
    worst_pos = worst_angle = 0.0
    for _ in range(N_CONFIGS):
        q = rng.uniform(arm.q_min, arm.q_max)
        pose = link_poses(scene.tree, dict(zip(arm_joints(side), q, strict=True)))[hand_frame(side)]
        ours = arm.fk(q)
        worst_pos = max(worst_pos, float(np.linalg.norm(pose[:3, 3] - ours[:3, 3])))
        worst_angle = max(worst_angle, _angle_deg(pose[:3, :3], ours[:3, :3]))
    print(f"{side}: worst {worst_pos * 1e3:.4f} mm, {worst_angle:.5f} deg over {N_CONFIGS}")
    assert worst_pos <= POSITION_TOL
    assert worst_angle <= ANGLE_TOL


def test_upper_body_draws_chest_arms_hands_head(scene) -> None:  # type: ignore[no-untyped-def]
    drawn = set(scene.tree.visuals)
    for link in ("chest", "head", "l_upper_arm", "r_forearm", "l_hand", "r_hand"):
        assert link in drawn
    assert not any("hip" in link or "leg" in link or "foot" in link for link in scene.tree.links)
    assert DRAWN_FROM == "chest" and "root_link" not in drawn


def test_every_visual_is_a_cached_glb(scene) -> None:  # type: ignore[no-untyped-def]
    description = json.loads(json.dumps(scene.description()))  # JSON-ready
    urls = [v["url"] for visuals in description["visuals"].values() for v in visuals]
    assert urls and len(urls) == sum(len(v) for v in scene.tree.visuals.values())
    for url in urls:
        path = scene.mesh_file(url.removeprefix("/meshes/"))
        assert path is not None and path.read_bytes()[:4] == b"glTF"  # GLB magic
    assert description["arms"]["left"][0] == "l_shoulder_pitch"
    assert description["hands"] == {"left": "l_hand_dh_frame", "right": "r_hand_dh_frame"}


def test_meshes_convert_once_into_the_cache(tmp_path: Path) -> None:
    """A second load converts nothing: the files are the first load's, untouched."""
    urdf, _, _ = model_files()
    small = [m for m in upper_body(urdf).mesh_files() if "shoulder" in m]
    first = load_scene(cache=tmp_path)
    stamps = {p: p.stat().st_mtime_ns for p in first.meshes.values()}
    again = load_scene(cache=tmp_path)
    assert {p: p.stat().st_mtime_ns for p in again.meshes.values()} == stamps
    assert all(glb_name(m) in {p.name for p in stamps} for m in small)
    assert all(p.is_relative_to(tmp_path) for p in stamps)


#: The decimated surfaces' distance to the model's, 95th percentile [m]: the links that move
#: (arms, forearms) keep their shape; the chest and the head, larger and still, lose more.
DEVIATION_TOL = {"arm": 1e-3, "forearm": 1e-3, "head": 2.5e-3, "chest": 7e-3}
MAX_TRIANGLES = 10_000  # the upper body's, all meshes (see bimanual.scene.meshes)


def _surface_gap(a: Any, b: Any, n: int = 10_000, dense: int = 300_000) -> np.ndarray:
    """Distances [mesh units] from points on each surface to the other (sampled densely)."""
    import trimesh
    from scipy.spatial import cKDTree

    def sample(mesh: Any, count: int, seed: int) -> np.ndarray:
        return trimesh.sample.sample_surface(mesh, count, seed=seed)[0]

    a, b = a.to_geometry(), b.to_geometry()
    return np.concatenate(
        [
            cKDTree(sample(b, dense, 1)).query(sample(a, n, 2))[0],
            cKDTree(sample(a, dense, 3)).query(sample(b, n, 4))[0],
        ]
    )


def test_decimated_meshes_keep_the_models_shape(scene) -> None:  # type: ignore[no-untyped-def]
    import trimesh

    _, packages, _ = model_files()
    visuals = [v for vs in scene.tree.visuals.values() for v in vs]
    triangles, checked = 0, {}
    for v in visuals:
        served = trimesh.load(scene.meshes[v.mesh], force="scene")
        triangles += sum(len(g.faces) for g in served.geometry.values())
        stem = Path(v.mesh).stem.removeprefix("icub_")  # chest, head, l_arm, r_forearm...
        part = stem.removeprefix("l_")  # the right side's meshes mirror the left's
        if part in DEVIATION_TOL and not stem.startswith("r_"):
            source = trimesh.load(resolve(v.mesh, packages), force="scene")
            gap = float(np.percentile(_surface_gap(source, served), 95)) * v.scale[0]
            checked[part] = gap
    print({k: f"{g * 1e3:.2f} mm" for k, g in checked.items()}, f"{triangles} triangles")
    assert set(checked) == set(DEVIATION_TOL)
    assert all(checked[k] <= tol for k, tol in DEVIATION_TOL.items()), checked
    assert triangles <= MAX_TRIANGLES
