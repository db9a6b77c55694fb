"""What the figures and animations need of a robot, read from its URDF: the base box and the
chain of joints from the base to each hand.

The URDF the FMUs carry is the source of every dimension; nothing here is typed twice. A base
with a ``<visual><geometry><box size=...>`` is drawn at that size, otherwise as the uniform box
with the base's principal inertia (for the reference cube, I = m a^2 / 6).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Significant digits of a box edge derived from an inertia: a URDF gives its inertias to about
#: six digits, so the edge is no more precise than that.
_INERTIA_DIGITS = 6


@dataclass(frozen=True)
class RobotGeometry:
    """The robot as drawn: its base box and, per arm, the joints from the base to the hand."""

    name: str
    base_link: str
    base_size: np.ndarray                 # (3,) edges of the base box along its x, y, z (m)
    parents: dict[str, tuple[str, str]]   # child link -> (joint, parent link)

    def chain(self, link: str) -> list[str]:
        """The joints from the base to ``link``, base side first."""
        if link != self.base_link and link not in self.parents:
            raise KeyError(f"robot '{self.name}' has no link '{link}'")
        joints: list[str] = []
        while link in self.parents:
            joint, link = self.parents[link]
            joints.append(joint)
        return joints[::-1]

    def leaves(self) -> list[str]:
        """Links that no joint has as its parent, in the file's order."""
        parents = {p for _, p in self.parents.values()}
        return [c for c in self.parents if c not in parents]

    def arms(self, min_joints: int = 2) -> list[str]:
        """The hand links by default: leaves at least ``min_joints`` joints from the base (the
        reaction wheels' rotors are one joint away)."""
        return [leaf for leaf in self.leaves() if len(self.chain(leaf)) >= min_joints]


def _round_significant(x: float, digits: int) -> float:
    if x == 0.0:
        return 0.0
    return round(x, digits - 1 - int(math.floor(math.log10(abs(x)))))


def _box_from_inertia(link: ET.Element) -> np.ndarray:
    inertial = link.find("inertial")
    if inertial is None:
        raise ValueError(f"link '{link.get('name')}' has neither a visual box nor an inertial")
    mass = float(inertial.find("mass").get("value"))  # type: ignore[union-attr]
    ie = inertial.find("inertia")
    if ie is None or mass <= 0.0:
        raise ValueError(f"link '{link.get('name')}' needs a positive mass and an inertia")
    i = np.array([float(ie.get(k, "0")) for k in ("ixx", "iyy", "izz")])
    # a solid box: Ixx = m (b^2 + c^2) / 12, ... -> a^2 = 6 (Iyy + Izz - Ixx) / m
    sq = 6.0 * (i.sum() - 2.0 * i) / mass
    return np.array([_round_significant(math.sqrt(max(s, 0.0)), _INERTIA_DIGITS) for s in sq])


def _box_size(link: ET.Element) -> np.ndarray:
    box = link.find("visual/geometry/box")
    if box is not None and box.get("size"):
        return np.array([float(v) for v in box.get("size", "").split()])
    return _box_from_inertia(link)


def read_urdf(path: str | Path) -> RobotGeometry:
    """Read the drawing geometry of a URDF file."""
    root = ET.parse(path).getroot()
    links = {ln.get("name", ""): ln for ln in root.findall("link")}
    parents: dict[str, tuple[str, str]] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ValueError(f"{path}: joint '{j.get('name')}' lacks a parent or child")
        parents[child.get("link", "")] = (j.get("name", ""), parent.get("link", ""))
    bases = [n for n in links if n not in parents]
    if len(bases) != 1:
        raise ValueError(f"{path}: expected one root link, found {bases}")
    return RobotGeometry(root.get("name", ""), bases[0], _box_size(links[bases[0]]), parents)


def joint_limits(path: str | Path) -> dict[str, tuple[float, float]]:
    """Joint name -> (effort, velocity) of every joint with a ``<limit>``, as the URDF gives
    them (0 where it gives none: no limit, as the C core reads them)."""
    out: dict[str, tuple[float, float]] = {}
    for j in ET.parse(path).getroot().findall("joint"):
        limit = j.find("limit")
        if limit is not None:
            out[j.get("name", "")] = (float(limit.get("effort", "0")),
                                      float(limit.get("velocity", "0")))
    return out
