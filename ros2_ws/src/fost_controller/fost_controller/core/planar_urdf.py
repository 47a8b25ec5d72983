"""URDF of a planar serial chain of revolute z-joints -> the numbers of :class:`.ArmModel`.

The chain is followed from the root link; ``revolute`` / ``continuous`` joints are the joints,
``fixed`` joints weld their child's ``<inertial>`` into the current body (parallel-axis
theorem: ``m = sum m_k``, ``c = sum m_k c_k / m``, ``izz = sum izz_k + m_k |c_k - c|^2``).
Every joint axis must be ``(0, 0, +-1)`` and every origin have zero roll and pitch (1e-12).
SI units throughout (m, kg, kg m^2, N·m). See :meth:`.ArmModel.from_urdf`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ['PlanarChain', 'parse_planar_chain']

#: Roll/pitch (rad) and in-plane axis components below which a URDF element counts as planar.
_PLANAR_TOL = 1e-12


class PlanarChain(NamedTuple):
    """The planar chain of a URDF, in the order of :class:`.ArmModel`'s constructor arguments.

    ``origins``: ``(x, y, yaw)`` of each joint in the previous body's frame (m, rad); ``tip``:
    ``(x, y)`` of the tip in the last body's frame (m); ``masses`` (kg), ``com`` ``(x, y)``
    (m, body frame) and ``izz`` (kg m^2, about the centre of mass) of each body; ``axes``:
    ``+-1`` (joint axis ``+-z``); ``joint_names``; ``effort_limits`` (N·m, inf if none).
    """

    origins: tuple[tuple[float, float, float], ...]
    tip: tuple[float, float]
    masses: tuple[float, ...]
    com: tuple[tuple[float, float], ...]
    izz: tuple[float, ...]
    axes: tuple[float, ...]
    joint_names: tuple[str, ...]
    effort_limits: tuple[float, ...]


def parse_planar_chain(xml_text: str) -> PlanarChain:
    """Parse the text of a URDF of a planar serial chain (for :meth:`.ArmModel.from_urdf`).

    The chain is followed from the root link (the one link that is no joint's child).
    ``revolute`` and ``continuous`` joints are the model's joints, in chain order; a
    ``fixed`` joint welds its child to the current body (its ``<inertial>`` is merged into
    that body's mass, centre of mass and ``izz``, parallel-axis theorem, exact for planar
    motion); links welded to the root do not move and their inertials are ignored. The tip
    of the last body is the origin of the last frame of the chain (a ``tool0`` frame on a
    fixed joint), or the last body's centre of mass if no frame follows the last joint.

    Planarity is required: every joint axis is ``(0, 0, +-1)`` and every joint origin has
    zero roll and pitch (tolerance 1e-12); z offsets are ignored (they move along the
    axes, without effect on planar dynamics). ``izz`` is the zz component of the inertia
    tensor rotated into the link frame by the inertial's ``rpy``.

    Raises
    ------
    ValueError
        Unparsable XML, not a serial chain, a non-planar or unsupported joint type
        (prismatic, floating, planar), or an invalid number.

    """
    if not isinstance(xml_text, str):
        raise ValueError(f'xml_text must be a str, got {type(xml_text).__name__}')
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        raise ValueError(f'xml_text is not well-formed XML: {exc}') from None
    if root.tag != 'robot':
        raise ValueError(f'URDF root element must be <robot>, got <{root.tag}>')
    links = {}
    for el in root.findall('link'):
        name = el.get('name')
        if not name:
            raise ValueError('URDF <link> without a name')
        if name in links:
            raise ValueError(f'URDF link {name!r} defined twice')
        links[name] = el
    children: dict[str, ET.Element] = {}
    child_links = set()
    for el in root.findall('joint'):
        name = el.get('name') or '?'
        parent = _child_attr(el, 'parent', 'link', name)
        child = _child_attr(el, 'child', 'link', name)
        for ln in (parent, child):
            if ln not in links:
                raise ValueError(f'URDF joint {name!r} refers to unknown link {ln!r}')
        if parent in children:
            raise ValueError(
                f'URDF link {parent!r} has more than one child joint '
                f'({children[parent].get("name")!r}, {name!r}): not a serial chain'
            )
        if child in child_links:
            raise ValueError(f'URDF link {child!r} is the child of more than one joint')
        children[parent] = el
        child_links.add(child)
    roots = [ln for ln in links if ln not in child_links]
    if len(roots) != 1:
        raise ValueError(f'URDF must have exactly one root link, got {roots!r}')

    origins: list[tuple[float, float, float]] = []
    axes: list[float] = []
    names: list[str] = []
    limits: list[float] = []
    bodies: list[list[tuple[float, float, float, float]]] = []  # (m, x, y, izz) parts
    # Transform (x, y, yaw) of the current link frame in the current body frame.
    tx, ty, tyaw = 0.0, 0.0, 0.0
    link = roots[0]
    seen = {link}
    frames_after_last_joint = False
    while True:
        if bodies:
            _merge_inertial(links[link], link, (tx, ty, tyaw), bodies[-1])
        joint = children.get(link)
        if joint is None:
            break
        jname = joint.get('name') or '?'
        jtype = joint.get('type')
        ox, oy, oyaw = _planar_origin(joint.find('origin'), f'joint {jname!r}')
        # Compose: joint origin expressed in the current body frame.
        c, s = math.cos(tyaw), math.sin(tyaw)
        jx, jy, jyaw = tx + c * ox - s * oy, ty + s * ox + c * oy, tyaw + oyaw
        if jtype in ('revolute', 'continuous'):
            origins.append((jx, jy, jyaw))
            axes.append(_axis_sign(joint.find('axis'), jname))
            names.append(jname)
            limits.append(_effort(joint.find('limit'), jname, jtype))
            bodies.append([])
            tx, ty, tyaw = 0.0, 0.0, 0.0
            frames_after_last_joint = False
        elif jtype == 'fixed':
            tx, ty, tyaw = jx, jy, jyaw
            frames_after_last_joint = bool(bodies)
        else:
            raise ValueError(
                f'URDF joint {jname!r} has type {jtype!r}; valid types: revolute, '
                'continuous, fixed (planar revolute chain)'
            )
        link = _child_attr(joint, 'child', 'link', jname)
        if link in seen:
            raise ValueError(f'URDF chain has a loop at link {link!r}')
        seen.add(link)
    if not origins:
        raise ValueError('URDF has no revolute or continuous joint')
    masses, com, izz = [], [], []
    for parts in bodies:
        m, (cx, cy), j = _combine(parts)
        masses.append(m)
        com.append((cx, cy))
        izz.append(j)
    tip = (tx, ty) if frames_after_last_joint else com[-1]
    return PlanarChain(
        tuple(origins), tip, tuple(masses), tuple(com), tuple(izz), tuple(axes), tuple(names),
        tuple(limits),
    )


# ---------------------------------------------------------------------- URDF helpers
def _child_attr(el: ET.Element, tag: str, attr: str, owner: str) -> str:
    sub = el.find(tag)
    value = None if sub is None else sub.get(attr)
    if not value:
        raise ValueError(f'URDF joint {owner!r} lacks <{tag} {attr}="...">')
    return value


def _floats(text: str | None, default: tuple[float, ...], what: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        vals = tuple(float(t) for t in text.split())
    except ValueError:
        raise ValueError(f'URDF {what} = {text!r} is not a list of numbers') from None
    if len(vals) != len(default) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f'URDF {what} = {text!r} must be {len(default)} finite numbers')
    return vals


def _planar_origin(el: ET.Element | None, what: str) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of an ``<origin>`` element; roll and pitch must be zero."""
    if el is None:
        return 0.0, 0.0, 0.0
    x, y, _ = _floats(el.get('xyz'), (0.0, 0.0, 0.0), f'{what} origin xyz')
    roll, pitch, yaw = _floats(el.get('rpy'), (0.0, 0.0, 0.0), f'{what} origin rpy')
    if abs(roll) > _PLANAR_TOL or abs(pitch) > _PLANAR_TOL:
        raise ValueError(
            f'URDF {what} origin rpy = ({roll!r}, {pitch!r}, {yaw!r}): roll and pitch must '
            'be 0 (planar chain about z); valid range: |roll|, |pitch| <= 1e-12'
        )
    return x, y, yaw


def _axis_sign(el: ET.Element | None, jname: str) -> float:
    # URDF's default axis is (1, 0, 0), not planar about z.
    ax = _floats(None if el is None else el.get('xyz'), (1.0, 0.0, 0.0), f'joint {jname!r} axis')
    norm = math.sqrt(sum(a * a for a in ax))
    if norm == 0.0 or abs(ax[0]) > _PLANAR_TOL * norm or abs(ax[1]) > _PLANAR_TOL * norm:
        raise ValueError(
            f'URDF joint {jname!r} axis = {ax!r}; valid values: (0, 0, +-1) (planar chain)'
        )
    return 1.0 if ax[2] > 0.0 else -1.0


def _effort(el: ET.Element | None, jname: str, jtype: str | None) -> float:
    if el is None or el.get('effort') is None:
        if jtype == 'revolute':
            raise ValueError(f'URDF revolute joint {jname!r} lacks <limit effort="...">')
        return math.inf
    (eff,) = _floats(el.get('effort'), (0.0,), f'joint {jname!r} limit effort')
    if eff <= 0.0:
        raise ValueError(
            f'URDF joint {jname!r} limit effort = {eff!r} is out of range; valid range: > 0'
        )
    return eff


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """URDF rotation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _merge_inertial(
    link_el: ET.Element,
    link: str,
    frame: tuple[float, float, float],
    parts: list[tuple[float, float, float, float]],
) -> None:
    """Append the link's ``<inertial>`` to ``parts`` as ``(m, x, y, izz)`` in the body frame.

    ``frame`` is ``(x, y, yaw)`` of the link frame in the body frame; ``izz`` is about the
    part's own centre of mass.
    """
    inertial = link_el.find('inertial')
    if inertial is None:
        return
    what = f'link {link!r} inertial'
    mass_el = inertial.find('mass')
    (m,) = _floats(None if mass_el is None else mass_el.get('value'), (0.0,), f'{what} mass')
    if m < 0.0:
        raise ValueError(f'URDF {what} mass = {m!r} is out of range; valid range: >= 0')
    org = inertial.find('origin')
    x, y, _ = _floats(None if org is None else org.get('xyz'), (0.0, 0.0, 0.0), f'{what} xyz')
    rpy = _floats(None if org is None else org.get('rpy'), (0.0, 0.0, 0.0), f'{what} rpy')
    izz = 0.0
    tensor = inertial.find('inertia')
    if tensor is not None:
        comps = {}
        for key in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz'):
            (comps[key],) = _floats(tensor.get(key, '0'), (0.0,), f'{what} {key}')
        inertia = np.array(
            [
                [comps['ixx'], comps['ixy'], comps['ixz']],
                [comps['ixy'], comps['iyy'], comps['iyz']],
                [comps['ixz'], comps['iyz'], comps['izz']],
            ]
        )
        rot = _rpy_matrix(*rpy)
        izz = float((rot @ inertia @ rot.T)[2, 2])
        if izz < 0.0:
            raise ValueError(f'URDF {what} izz = {izz!r} is out of range; valid range: >= 0')
    fx, fy, fyaw = frame
    c, s = math.cos(fyaw), math.sin(fyaw)
    bx, by = fx + c * x - s * y, fy + s * x + c * y
    parts.append((m, bx, by, izz))


def _combine(
    parts: list[tuple[float, float, float, float]],
) -> tuple[float, tuple[float, float], float]:
    """Mass, centre of mass and ``izz`` about it of rigidly joined parts (parallel axes).

    ``m = sum m_k``, ``c = sum m_k c_k / m``, ``izz = sum izz_k + m_k |c_k - c|^2``. A single
    part is returned unchanged (no rounding); a massless body has its centre at the origin.
    """
    if not parts:
        return 0.0, (0.0, 0.0), 0.0
    if len(parts) == 1:
        m, x, y, j = parts[0]
        return m, ((x, y) if m > 0.0 else (0.0, 0.0)), j
    m = sum(p[0] for p in parts)
    if m > 0.0:
        cx = sum(p[0] * p[1] for p in parts) / m
        cy = sum(p[0] * p[2] for p in parts) / m
    else:
        cx = cy = 0.0
    j = sum(p[3] + p[0] * ((p[1] - cx) ** 2 + (p[2] - cy) ** 2) for p in parts)
    return m, (cx, cy), j
