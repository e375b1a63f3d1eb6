"""The robot's meshes as binary glTF (GLB), converted once into the user's cache folder.

``icub-models`` ships its meshes as COLLADA (``.dae``) files, which a browser cannot load;
trimesh (MIT; COLLADA through pycollada, BSD) reads each one with its materials and writes a
GLB that three.js's ``GLTFLoader`` reads. The GLBs go into
``$XDG_CACHE_HOME/bimanual/meshes/<key>/`` (``~/.cache`` by default), where ``<key>`` names
the model, the icub-models version and the conversion (:func:`conversion_key`), so a change
of either converts again and nothing converted is ever committed. A file is written under a
temporary name and renamed, so an interrupted conversion leaves no half file.

Each file is also decimated (quadric decimation, ``fast-simplification``, MIT) to at most
:data:`FACES_PER_MESH` triangles: see there why.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bimanual.errors import InputError

#: Bump when the conversion changes, so that caches made by older code are not used.
CONVERTER_VERSION = "1"
#: Triangles kept per mesh file at most (the chest has 9,500, the head 6,600, an upper arm
#: 2,000): a browser without a GPU (headless chromium renders with SwiftShader, on the CPU)
#: spends about 1 ms of CPU per 1,000 triangles a frame (measured: the robot's 14,400 at 3,000
#: a file cost 16 ms of a 27 ms frame), so the upper body is drawn with 9,900. The surfaces
#: stay within 0.6 mm of the model's (95th percentile) on the arms, 1.8 mm on the head and
#: 6 mm on the chest (tests/scene/test_scene.py measures it).
FACES_PER_MESH = 1500
#: A part with fewer triangles than this is kept as it is (a box, a cylinder).
FACES_KEPT = 200


def conversion_key() -> str:
    """Names the conversion in the cache folder: its version and its triangle budget."""
    return f"c{CONVERTER_VERSION}-f{FACES_PER_MESH}"


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/bimanual/meshes`` (``~/.cache/bimanual/meshes`` by default)."""
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "bimanual" / "meshes"


def glb_name(mesh_uri: str) -> str:
    """The cached GLB's file name of a URDF mesh URI: its stem and a short digest of the URI.

    The digest keeps two meshes of the same stem in different folders apart.
    """
    stem = Path(mesh_uri).stem
    digest = hashlib.sha256(mesh_uri.encode()).hexdigest()[:8]
    return f"{stem}-{digest}.glb"


def resolve(mesh_uri: str, package_dirs: dict[str, Path]) -> Path:
    """The file of a ``package://NAME/...`` (or plain path) URI.

    Raises
    ------
    InputError
        If the URI names an unknown package or the file is missing.
    """
    if mesh_uri.startswith("package://"):
        package, _, rest = mesh_uri.removeprefix("package://").partition("/")
        if package not in package_dirs:
            raise InputError(f"mesh {mesh_uri}: unknown package {package!r}")
        path = package_dirs[package] / rest
    else:
        path = Path(mesh_uri.removeprefix("file://"))
    if not path.is_file():
        raise InputError(f"mesh {mesh_uri}: file not found ({path})")
    return path


def convert(source: Path, target: Path) -> Path:
    """Convert one mesh file to GLB at ``target`` (atomically) and return ``target``."""
    import trimesh  # a runtime dependency; imported here so that the page loads fast

    try:
        scene = trimesh.load(source, force="scene")
    except Exception as exc:  # trimesh raises many kinds for a bad file
        raise InputError(f"{source}: cannot read this mesh ({exc})") from exc
    decimate(scene, FACES_PER_MESH)
    data = scene.export(file_type="glb")  # type: ignore[call-arg]
    partial = target.with_name(f".{target.name}.{os.getpid()}.part")
    partial.write_bytes(data)
    partial.replace(target)
    return target


def decimate(scene: Any, max_faces: int) -> None:
    """Reduce ``scene``'s parts (quadric decimation) to about ``max_faces`` in all, in place.

    Each part larger than :data:`FACES_KEPT` keeps its share of the budget; its material
    (the colour) is carried over, since decimation drops the visual.
    """
    import trimesh

    total = sum(len(g.faces) for g in scene.geometry.values())
    if total <= max_faces:
        return
    ratio = max_faces / total
    for name, mesh in list(scene.geometry.items()):
        if len(mesh.faces) <= FACES_KEPT:
            continue
        # COLLADA repeats a vertex for every face that uses it; merged, the surface is one
        # connected mesh that decimation can collapse without tearing it apart.
        mesh = mesh.copy()
        mesh.merge_vertices(merge_tex=True, merge_norm=True)
        faces = max(FACES_KEPT, int(len(mesh.faces) * ratio))
        reduced = mesh.simplify_quadric_decimation(face_count=faces)
        material = getattr(mesh.visual, "material", None)
        if material is not None:
            reduced.visual = trimesh.visual.TextureVisuals(material=material)
        scene.geometry[name] = reduced


def converted(
    mesh_uris: Iterable[str], package_dirs: dict[str, Path], folder: Path
) -> dict[str, Path]:
    """Every mesh as a GLB in ``folder``, converting only the missing ones.

    Parameters
    ----------
    mesh_uris : iterable of str
        The URDF's mesh URIs.
    package_dirs : dict
        The folder of each ``package://`` name.
    folder : Path
        The cache folder of this model (made if missing).

    Returns
    -------
    dict
        The GLB file of each URI.
    """
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for uri in mesh_uris:
        target = folder / glb_name(uri)
        if not target.is_file():
            convert(resolve(uri, package_dirs), target)
        out[uri] = target
    return out
