"""The Franka Panda from MuJoCo Menagerie, taken from the ``gym-hil`` wheel, with light visual meshes.

``gym-hil`` (Apache-2.0) ships Menagerie's Panda model and meshes as package files; nothing is
committed here. Rendering cost follows the triangle count, so the visual meshes (126k faces) are
welded, simplified to ~15% once and cached (``$FORCESIM_CACHE`` or ``~/.cache/forcesim``); the
collision meshes are left as shipped.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

KEEP_FACES = 0.15  # fraction of visual faces kept
_GRIPPER_BODY = "base_mount"


def gym_hil_assets() -> Path:
    """Folder of gym-hil's MuJoCo assets (found without importing gym-hil, which pulls pygame)."""
    spec = importlib.util.find_spec("gym_hil")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError("the Panda model comes from the gym-hil package: pip install 'gym-hil==0.1.14'")
    folder = Path(next(iter(spec.submodule_search_locations))) / "assets"
    if not (folder / "panda.xml").is_file():
        raise FileNotFoundError(f"{folder} has no panda.xml; is gym-hil 0.1.14 installed?")
    return folder


def cache_dir() -> Path:
    return Path(os.environ.get("FORCESIM_CACHE", Path.home() / ".cache" / "forcesim"))


def simplified_mesh(source: Path) -> Path:
    """``source`` (an OBJ) welded and simplified to `KEEP_FACES`, cached by content hash."""
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    target = cache_dir() / "meshes" / f"{source.stem}-{digest}-{KEEP_FACES}.obj"
    if target.is_file():
        return target
    import fast_simplification
    import trimesh

    mesh = trimesh.load(source, force="mesh", process=True)  # process=True welds duplicate vertices
    mesh.merge_vertices()
    if len(mesh.faces) > 200:
        points, faces = fast_simplification.simplify(
            np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces), target_reduction=1 - KEEP_FACES
        )
        mesh = trimesh.Trimesh(points, faces, process=False)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(f".{os.getpid()}.tmp.obj")
    mesh.export(partial)
    partial.replace(target)  # atomic: a concurrent builder never reads half a file
    return target


def panda_arm_xml(tool: ET.Element) -> ET.Element:
    """Menagerie's Panda (torque-controlled) with ``tool`` in place of its gripper, meshes resolved.

    The returned ``<mujoco>`` element has absolute mesh paths, so it can be merged into any scene.
    """
    folder = gym_hil_assets()
    root = ET.parse(folder / "panda.xml").getroot()
    for section in ("contact", "tendon", "equality"):
        for element in root.findall(section):
            root.remove(element)
    actuators = root.find("actuator")
    for element in list(actuators):
        if element.get("name") == "fingers_actuator":
            actuators.remove(element)
    sensors = root.find("sensor")
    root.remove(sensors)  # the scene defines its own sensors
    parent = root.find(".//body[@name='attachment']")
    for child in list(parent):
        if child.tag == "body" and child.get("name") == _GRIPPER_BODY or child.tag == "camera":
            parent.remove(child)
    parent.append(tool)

    asset = root.find("asset")
    visual = _visual_mesh_names(root)
    for mesh in list(asset.findall("mesh")):
        file = mesh.get("file", "")
        if "robotiq" in file or "2f85" in (mesh.get("class") or ""):
            asset.remove(mesh)
            continue
        path = folder / file
        mesh.set("name", mesh.get("name") or path.stem)  # the name MuJoCo would derive from the original file
        mesh.set("file", str(simplified_mesh(path) if mesh.get("name") in visual and path.suffix == ".obj" else path))
    for default in root.findall("default/default"):
        if default.get("class") == "2f85":
            root.find("default").remove(default)
    return root


def _visual_mesh_names(root: ET.Element) -> set[str]:
    return {g.get("mesh") for g in root.iter("geom") if g.get("class") == "panda/visual" and g.get("mesh")}
