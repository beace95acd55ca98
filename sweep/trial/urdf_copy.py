"""A copy of a URDF with its base link's centre of mass moved (the perturbation ``com_offset_m``): XML only."""

from __future__ import annotations

import contextlib
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from sweep.config.errors import ConfigError


@contextlib.contextmanager
def model_file(urdf: Path, com_offset_m: tuple[float, float, float]):
    """The URDF to load: ``urdf`` itself, or a copy whose base link's centre of mass is moved by ``com_offset_m``
    (mesh paths made absolute, so the copy loads from a temporary folder)."""
    if not any(com_offset_m):
        yield urdf
        return
    tree = ET.parse(urdf)
    root = tree.getroot()
    children = {j.find("child").get("link") for j in root.iter("joint") if j.find("child") is not None}
    base = next(link for link in root.iter("link") if link.get("name") not in children)
    inertial = base.find("inertial")
    if inertial is None:
        raise ConfigError(f"perturb.com_offset_m needs an <inertial> on the base link of {urdf.name}")
    origin = inertial.find("origin")
    if origin is None:
        origin = ET.SubElement(inertial, "origin")
    xyz = [float(v) for v in (origin.get("xyz") or "0 0 0").split()]
    origin.set("xyz", " ".join(repr(a + b) for a, b in zip(xyz, com_offset_m, strict=True)))
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str(urdf.parent / name))
    with tempfile.TemporaryDirectory(prefix="cpg-model-") as tmp:
        path = Path(tmp) / urdf.name
        tree.write(path)
        yield path
