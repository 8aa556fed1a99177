"""Reading URDF and SRDF files: joints, mesh URIs, planning groups, disabled collision pairs.

Pinocchio builds the kinematic model; this module reads what Pinocchio does not keep
(fixed joints, SRDF groups and named states) and checks mesh files before Pinocchio
opens them, so that a missing mesh is an error that names the file and the link.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from planner.errors import GroupNotFound, InvalidValue, MeshNotFound, SceneFileError


@dataclass(frozen=True)
class UrdfJoint:
    """A joint as written in the URDF (fixed joints included)."""

    name: str
    type: str  # revolute | continuous | prismatic | fixed | floating | planar
    parent: str  # parent link
    child: str  # child link


@dataclass(frozen=True)
class MeshRef:
    """A mesh referenced by a link, with the file it resolves to (None if not found)."""

    link: str
    role: str  # "collision" | "visual"
    uri: str
    path: str | None
    tried: tuple[str, ...]


@dataclass(frozen=True)
class UrdfInfo:
    """What this library needs from a URDF besides Pinocchio's model."""

    name: str
    links: tuple[str, ...]
    joints: dict[str, UrdfJoint]
    meshes: tuple[MeshRef, ...]

    def parent_joint(self, link: str) -> UrdfJoint | None:
        """The joint whose child is `link` (None for the root)."""
        for j in self.joints.values():
            if j.child == link:
                return j
        return None


def _parse_xml(path: str | os.PathLike) -> ET.Element:
    try:
        return ET.parse(os.fspath(path)).getroot()
    except FileNotFoundError:
        raise SceneFileError(os.fspath(path), "file not found") from None
    except ET.ParseError as e:
        raise SceneFileError(os.fspath(path), f"not valid XML ({e})") from None


def resolve_uri(uri: str, base_dir: str, package_dirs: list[str]) -> tuple[str | None, list[str]]:
    """Resolve a URDF mesh URI to a file: `package://pkg/rest` is looked up as `dir/pkg/rest`.

    Returns the path (None if no candidate exists) and the candidates tried.
    """
    tried: list[str] = []
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        for d in package_dirs:
            tried.append(os.path.join(d, rest))
    elif uri.startswith("file://"):
        tried.append(uri[len("file://") :])
    elif os.path.isabs(uri):
        tried.append(uri)
    else:
        tried.append(os.path.join(base_dir, uri))
    for cand in tried:
        if os.path.isfile(cand):
            return os.path.normpath(cand), tried
    return None, tried


def read_urdf(path: str | os.PathLike, package_dirs: list[str]) -> UrdfInfo:
    """Read links, joints and mesh references of a URDF file."""
    root = _parse_xml(path)
    if root.tag != "robot":
        raise SceneFileError(os.fspath(path), f"root element is <{root.tag}>, expected <robot>")
    base_dir = str(Path(path).resolve().parent)
    links = tuple(el.get("name", "") for el in root.findall("link"))
    joints: dict[str, UrdfJoint] = {}
    for el in root.findall("joint"):
        parent = el.find("parent")
        child = el.find("child")
        if parent is None or child is None:
            raise SceneFileError(os.fspath(path), f"joint '{el.get('name')}' lacks parent or child")
        joints[el.get("name", "")] = UrdfJoint(
            el.get("name", ""), el.get("type", ""), parent.get("link", ""), child.get("link", "")
        )
    meshes = []
    for el in root.findall("link"):
        for role in ("collision", "visual"):
            for part in el.findall(role):
                mesh = part.find("geometry/mesh")
                if mesh is None:
                    continue
                uri = mesh.get("filename", "")
                resolved, tried = resolve_uri(uri, base_dir, package_dirs)
                meshes.append(MeshRef(el.get("name", ""), role, uri, resolved, tuple(tried)))
    return UrdfInfo(root.get("name", ""), links, joints, tuple(meshes))


def check_meshes(info: UrdfInfo) -> None:
    """Raise `MeshNotFound` for the first mesh that does not resolve to a file."""
    for m in info.meshes:
        if m.path is None:
            raise MeshNotFound(m.uri, f"link '{m.link}' ({m.role})", m.tried)


@dataclass(frozen=True)
class GroupSpec:
    """A planning group as the SRDF writes it."""

    name: str
    joints: tuple[str, ...] = ()
    links: tuple[str, ...] = ()
    chains: tuple[tuple[str, str], ...] = ()  # (base_link, tip_link)
    subgroups: tuple[str, ...] = ()
    passive: tuple[str, ...] = ()


@dataclass(frozen=True)
class SrdfInfo:
    """Groups, named group states and disabled collision pairs of an SRDF."""

    groups: dict[str, GroupSpec] = field(default_factory=dict)
    group_states: dict[tuple[str, str], dict[str, float]] = field(default_factory=dict)
    disabled_collisions: frozenset[frozenset[str]] = frozenset()
    passive_joints: frozenset[str] = frozenset()


def read_srdf(path: str | os.PathLike) -> SrdfInfo:
    """Read an SRDF file."""
    root = _parse_xml(path)
    groups: dict[str, GroupSpec] = {}
    for g in root.findall("group"):
        name = g.get("name", "")
        spec = GroupSpec(
            name=name,
            joints=tuple(e.get("name", "") for e in g.findall("joint")),
            links=tuple(e.get("name", "") for e in g.findall("link")),
            chains=tuple(
                (e.get("base_link", ""), e.get("tip_link", "")) for e in g.findall("chain")
            ),
            subgroups=tuple(e.get("name", "") for e in g.findall("group")),
            passive=tuple(e.get("name", "") for e in g.findall("passive_joint")),
        )
        if name in groups:  # an SRDF may split one group over several elements
            old = groups[name]
            spec = GroupSpec(
                name,
                old.joints + spec.joints,
                old.links + spec.links,
                old.chains + spec.chains,
                old.subgroups + spec.subgroups,
                old.passive + spec.passive,
            )
        groups[name] = spec
    states: dict[tuple[str, str], dict[str, float]] = {}
    for s in root.findall("group_state"):
        values: dict[str, float] = {}
        for j in s.findall("joint"):
            try:
                values[j.get("name", "")] = float(j.get("value", "").split()[0])
            except (ValueError, IndexError):
                raise SceneFileError(
                    os.fspath(path),
                    f"group_state '{s.get('name')}': bad value for '{j.get('name')}'",
                ) from None
        states[(s.get("group", ""), s.get("name", ""))] = values
    disabled = frozenset(
        frozenset((d.get("link1", ""), d.get("link2", "")))
        for d in root.findall("disable_collisions")
    )
    passive = frozenset(p.get("name", "") for p in root.findall("passive_joint"))
    return SrdfInfo(groups, states, disabled, passive)


def group_joint_names(srdf: SrdfInfo, urdf: UrdfInfo, group: str) -> list[str]:
    """Joint names of an SRDF group (fixed joints included; the caller keeps the movable ones).

    Follows MoveIt's rules: a chain contributes every joint from base to tip, a link its
    parent joint, a subgroup its own joints.
    """
    if group not in srdf.groups:
        raise GroupNotFound(group, srdf.groups)
    seen: list[str] = []

    def add(name: str) -> None:
        if name not in seen:
            seen.append(name)

    def visit(gname: str, stack: tuple[str, ...]) -> None:
        if gname in stack:
            raise InvalidValue(f"SRDF group '{group}'", f"subgroups form a cycle through '{gname}'")
        if gname not in srdf.groups:
            raise GroupNotFound(gname, srdf.groups)
        spec = srdf.groups[gname]
        for j in spec.joints:
            add(j)
        for link in spec.links:
            pj = urdf.parent_joint(link)
            if pj is not None:
                add(pj.name)
        for base, tip in spec.chains:
            chain: list[str] = []
            link = tip
            while link != base:
                pj = urdf.parent_joint(link)
                if pj is None:
                    raise InvalidValue(
                        f"SRDF group '{gname}'", f"link '{base}' is not an ancestor of '{tip}'"
                    )
                chain.append(pj.name)
                link = pj.parent
            for j in reversed(chain):
                add(j)
        for sub in spec.subgroups:
            visit(sub, stack + (gname,))
        for p in spec.passive:
            if p in seen:
                seen.remove(p)

    visit(group, ())
    return seen
