"""Read a robot description (URDF) into the Lagrangian of a :class:`~lmict.symbolic.model.plant.Plant`.

A URDF names links (rigid bodies with an optional ``<inertial>``) and joints (each moving a child link
relative to its parent).  :func:`read_urdf` reads the few elements that carry the dynamics and builds
the kinetic and potential energies and the Rayleigh dissipation of the tree with CasADi (a
:class:`UrdfModel`); :meth:`Plant.from_urdf` hands them to :meth:`Plant.from_lagrangian`, whose
Lagrange–Euler derivation gives M and N: nothing of a rigid-body library is used.

URDF conventions, as read here
------------------------------
* A joint's ``<origin xyz rpy>`` places the joint frame in the parent link's frame,
  :math:`X = (R_0, p_0)` with :math:`R_0 = R_z(\\text{yaw}) R_y(\\text{pitch}) R_x(\\text{roll})`; the child
  link's frame is the joint frame moved by the joint: a rotation by q about the unit ``<axis xyz>``
  (revolute, continuous; :math:`R_j = \\cos q\\,1 + \\sin q\\,[a]_\\times + (1-\\cos q)\\,a a^T`) or a
  translation :math:`a q` (prismatic).  The axis is given in the joint frame, defaults to (1, 0, 0) and is
  normalized; a zero axis is refused.  Joint limits are not part of the model and are ignored.
* A link's ``<inertial>`` has an ``<origin xyz rpy>`` placing the centre-of-mass frame in the link frame,
  a ``<mass value>`` and the six entries ``ixx ixy ixz iyy iyz izz`` of the inertia tensor about the centre
  of mass in that frame (a missing entry is 0).  A link without ``<inertial>`` is massless.  Masses must be
  non-negative and inertia tensors positive semi-definite (zero eigenvalues allowed: point masses, thin
  rods); every number must be finite and at most :data:`MAX_MAGNITUDE` in size.
* Fixed joints are merged: a link fixed to its parent is one rigid body with it.  The parts, expressed
  in the frame of the body's first link (:math:`c' = R c + p`, :math:`I' = R I R^T`), are lumped into
  :math:`m = \\sum m_k`, :math:`c = \\sum m_k c'_k / m` and, by the parallel-axis theorem,
  :math:`I = \\sum I'_k + m_k(|d_k|^2 1 - d_k d_k^T)` with :math:`d_k = c'_k - c`.
* The one root link is the fixed base (a link called ``world`` that a joint names as its parent need not
  be declared); ``floating`` and ``planar`` joints and ``mimic`` joints are refused.
* Coordinates are the revolute, continuous and prismatic joints in the order they appear in the file,
  named as the joints (which must be ASCII identifiers); units rad, or m for prismatic joints.
* ``<transmission>``, ``<gazebo>``, ``<material>``, ``<frame>``, ``<visual>``, ``<collision>``, ``<limit>``
  and every other element are ignored; XML namespaces are dropped from the tag names.

The Lagrangian
--------------
For each moving body b (after merging) with world pose :math:`(R_b(q), p_b(q))`, mass :math:`m_b`, centre
of mass :math:`c_b` and inertia :math:`I_b` about it (both in the body frame):

.. math::

    p_{c,b} = p_b + R_b c_b,\\qquad v_{c,b} = \\frac{\\partial p_{c,b}}{\\partial q}\\dot q,\\qquad
    \\omega_b = R_{j}^T R_0^T \\omega_{\\text{parent}} + a\\,\\dot q_j\\ (\\text{revolute}),

    T = \\sum_b \\tfrac12 m_b |v_{c,b}|^2 + \\tfrac12 \\omega_b^T I_b \\omega_b,\\qquad
    V = -\\sum_b m_b\\, g\\, u^T p_{c,b},\\qquad D = \\sum_j \\tfrac12 b_j \\dot q_j^2,

with :math:`\\omega_b` the body's angular velocity in its own frame (so :math:`\\omega_b^T I_b\\omega_b =
\\omega^T R_b I_b R_b^T\\omega` with :math:`\\omega` in the world frame), the gravity vector written
:math:`g u` (:math:`|u| = 1`) and :math:`b_j` the ``<dynamics damping>`` of joint j.  The masses
``m_<link>`` (a merged body is named after its first link and carries the lumped mass), the dampings
``b_<joint>`` and ``g`` are plant parameters (they print and :meth:`Plant.with_params` varies them); the
geometry, centres of mass and inertia tensors stay numbers.  ``<dynamics friction>`` (Coulomb friction)
is refused when nonzero: lmict models no discontinuous :math:`\\operatorname{sign}\\dot q` term, and
``friction="ignore"`` drops it (keeping the damping).

Safety: the file is read as data only.  It is parsed by ``defusedxml`` with DTDs, entities and external
references forbidden, and refused beyond :data:`MAX_BYTES`.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import ParseError, fromstring

from ..errors import PlantDefinitionError, ProblemSizeError

log = logging.getLogger(__name__)

__all__ = ["MAX_BYTES", "MAX_MAGNITUDE", "STANDARD_GRAVITY", "UrdfModel", "read_urdf"]

#: largest URDF file read, bytes
MAX_BYTES = 10 * 2**20
#: at most this many movable joints: the symbolic derivation (angle sums normalized in sines and cosines of
#: single joints) grows exponentially with the chain; measured on a planar chain (loaded 2-core machine): 3
#: joints 1.5 s, 4 joints 6.7 s, 5 joints 44 s, 6 joints over 100 s
MAX_MOVABLE = 5
#: largest magnitude of a number in the file (a mass of 1e308 is finite but overflows when squared)
MAX_MAGNITUDE = 1e9
#: the default gravity vector, m/s^2: -z in the world frame, as URDF tools assume
STANDARD_GRAVITY = (0, 0, -9.81)
#: the name of the fixed base a joint may name as its parent without declaring it
WORLD = "world"
_UNITS = {"revolute": "rad", "continuous": "rad", "prismatic": "m"}
_TYPES = (*_UNITS, "fixed")
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: rotation and axis entries this close to 0 or +-1 are taken exact (rounding of quarter turns, cos(pi/2))
_SNAP = 1e-15


@dataclass(frozen=True, eq=False)
class _Inertial:
    """Mass, centre of mass c and inertia I about it, both in the frame of the link (or body) that owns it."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, eq=False)
class _Joint:
    """One ``<joint>``: origin (R0, p0) in the parent's frame, unit axis in the joint frame, damping."""

    name: str
    kind: str
    parent: str
    child: str
    R0: np.ndarray
    p0: np.ndarray
    axis: np.ndarray
    damping: float
    friction: float


def _tag(el: Any) -> str:
    """The element's tag without its XML namespace ('' for comments and processing instructions)."""
    return el.tag.rsplit("}", 1)[-1] if isinstance(el.tag, str) else ""


def _snap(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a[np.abs(a) < _SNAP] = 0.0
    for s in (1.0, -1.0):
        a[np.abs(a - s) < _SNAP] = s
    return a


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: :math:`R_z(y) R_y(p) R_x(r)`."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return _snap(Rz @ Ry @ Rx)


class _Reader:
    """Parses the elements of one file; every refusal names the file and the element."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, element: str, msg: str) -> PlantDefinitionError:
        return PlantDefinitionError(f"{self.where}: {element}: {msg}")

    def numbers(self, text: str | None, count: int, element: str, default: Sequence[float] | None) -> np.ndarray:
        """``count`` finite numbers of at most MAX_MAGNITUDE from a space-separated attribute (``default``
        when it is absent; None: required)."""
        if text is None:
            if default is None:
                raise self.fail(element, "is missing")
            return np.array(default, dtype=float)
        tokens = text.split()
        if len(tokens) != count:
            raise self.fail(element, f"{text!r} must be {count} number{'s' if count > 1 else ''}")
        out = []
        for tok in tokens:
            if not _NUMBER.fullmatch(tok):
                low = tok.lower().lstrip("+-")
                why = ("is not finite" if low in ("nan", "inf", "infinity") else
                       "is an unexpanded xacro expression; run xacro on the file first" if "$" in tok else
                       "is not a number")
                raise self.fail(element, f"{tok!r} {why}")
            v = float(tok)
            if not abs(v) <= MAX_MAGNITUDE:
                raise self.fail(element, f"{tok} is beyond {MAX_MAGNITUDE:g} in magnitude (a number that large "
                                         "overflows or swamps the others); refused")
            out.append(v)
        return np.array(out)

    def one(self, el: Any, tag: str, element: str, required: bool = False) -> Any:
        """The single child ``<tag>`` of ``el`` (None when absent and not required)."""
        found = [c for c in el if _tag(c) == tag]
        if len(found) > 1:
            raise self.fail(element, f"has {len(found)} <{tag}> elements; at most one is allowed")
        if required and not found:
            raise self.fail(element, f"has no <{tag}>")
        return found[0] if found else None

    def name(self, el: Any, what: str) -> str:
        nm = el.get("name")
        if not nm or not nm.strip():
            raise self.fail(f"a <{what}>", "has no name attribute")
        return nm

    def origin(self, el: Any, element: str) -> tuple[np.ndarray, np.ndarray]:
        """(R, p) of the ``<origin>`` child of ``el`` (identity when absent)."""
        o = self.one(el, "origin", element)
        if o is None:
            return np.eye(3), np.zeros(3)
        p = self.numbers(o.get("xyz"), 3, f"{element} <origin xyz>", (0, 0, 0))
        rpy = self.numbers(o.get("rpy"), 3, f"{element} <origin rpy>", (0, 0, 0))
        return _rpy(*rpy), p

    def inertial(self, link: Any, name: str) -> _Inertial | None:
        element = f"link {name!r}"
        el = self.one(link, "inertial", element)
        if el is None:
            return None
        element = f"{element} <inertial>"
        R, c = self.origin(el, element)
        mass_el = self.one(el, "mass", element, required=True)
        (mass,) = self.numbers(mass_el.get("value"), 1, f"{element} <mass value>", None)
        if mass < 0:
            raise self.fail(f"{element} <mass value>", f"the mass {mass:g} is negative")
        i_el = self.one(el, "inertia", element)
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: self.numbers(None if i_el is None else i_el.get(k), 1, f"{element} <inertia {k}>", (0,))[0]
             for k in keys}
        inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                            [v["ixz"], v["iyz"], v["izz"]]])
        w = np.linalg.eigvalsh(inertia)
        if w[0] < -1e-12 * max(1e-300, float(np.abs(w).max())):
            raise self.fail(f"{element} <inertia>", f"the inertia tensor is not positive semi-definite (eigenvalues "
                                                    f"{np.round(w, 12).tolist()}); give the tensor about the centre "
                                                    "of mass")
        return _Inertial(mass, c, R @ inertia @ R.T)

    def joint(self, el: Any) -> _Joint:
        name = self.name(el, "joint")
        element = f"joint {name!r}"
        kind = el.get("type")
        if kind in ("floating", "planar"):
            raise self.fail(element, f"is a {kind} joint; lmict models fixed-base robots with revolute, continuous "
                                     "and prismatic joints only")
        if kind not in _TYPES:
            raise self.fail(element, f"has type {kind!r}; the types read are {list(_TYPES)}")
        if self.one(el, "mimic", element) is not None:
            raise self.fail(element, "is a mimic joint (its motion copies another joint's); lmict gives every "
                                     "movable joint its own coordinate: remove the <mimic> or make the joint fixed")
        links = []
        for end in ("parent", "child"):
            link = self.one(el, end, element, required=True).get("link")
            if not link:
                raise self.fail(f"{element} <{end}>", "has no link attribute")
            links.append(link)
        R0, p0 = self.origin(el, element)
        axis = np.array([1.0, 0.0, 0.0])
        damping = friction = 0.0
        if kind != "fixed":
            a = self.one(el, "axis", element)
            axis = self.numbers(None if a is None else a.get("xyz"), 3, f"{element} <axis xyz>", (1, 0, 0))
            norm = float(np.linalg.norm(axis))
            if norm == 0.0:
                raise self.fail(f"{element} <axis xyz>", "the axis is zero; give the direction of the joint")
            axis = _snap(axis / norm)
            dyn = self.one(el, "dynamics", element)
            dyn = {} if dyn is None else dyn.attrib
            for key in ("damping", "friction"):
                (val,) = self.numbers(dyn.get(key), 1, f"{element} <dynamics {key}>", (0,))
                if val < 0:
                    raise self.fail(f"{element} <dynamics {key}>", f"{val:g} is negative")
                if key == "damping":
                    damping = val
                else:
                    friction = val
        return _Joint(name, kind, links[0], links[1], R0, p0, axis, damping, friction)


def _read(where: str, path: os.PathLike | str) -> Any:
    """The root ``<robot>`` element of the file, parsed safely."""
    try:
        if not os.path.isfile(path):
            raise PlantDefinitionError(f"{where}: no such URDF file (or not a regular file)")
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as err:
        raise PlantDefinitionError(f"{where}: cannot read the URDF ({err.strerror or err})") from None
    if len(data) > MAX_BYTES:
        raise PlantDefinitionError(f"{where}: the file is larger than {MAX_BYTES // 2**20} MB; refused (a robot "
                                   "description is a few hundred kB at most)")
    try:
        root = fromstring(data, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as err:
        raise PlantDefinitionError(f"{where}: the XML has a DTD, an entity or an external reference "
                                   f"({type(err).__name__}); lmict reads plain URDF only") from None
    except (ParseError, ValueError, UnicodeError) as err:
        raise PlantDefinitionError(f"{where}: not well-formed XML ({err})") from None
    if _tag(root) != "robot":
        raise PlantDefinitionError(f"{where}: the root element is <{_tag(root)}>, not <robot>; is this a URDF?")
    return root


def _tree(rd: _Reader, links: dict[str, _Inertial | None], joints: list[_Joint]) -> tuple[str, list[_Joint]]:
    """The root link and the joints in an order where each joint's parent link comes first."""
    parent_of: dict[str, _Joint] = {}
    for j in joints:
        for end, link in (("parent", j.parent), ("child", j.child)):
            if link not in links and not (end == "parent" and link == WORLD):
                raise rd.fail(f"joint {j.name!r} <{end} link>", f"link {link!r} does not exist; the links are "
                                                                f"{sorted(links)}")
        if j.parent == j.child:
            raise rd.fail(f"joint {j.name!r}", f"connects link {j.child!r} to itself (a cycle)")
        if j.child in parent_of:
            raise rd.fail(f"joint {j.name!r}", f"link {j.child!r} is already the child of joint "
                                               f"{parent_of[j.child].name!r}; a URDF is a tree (no closed chains)")
        parent_of[j.child] = j
    if any(j.parent == WORLD for j in joints):
        links.setdefault(WORLD, None)
    roots = [nm for nm in links if nm not in parent_of]
    if len(roots) != 1:
        if not roots:
            raise rd.fail("joints", "every link has a parent joint: the joints form a cycle, no root link")
        raise rd.fail("links", f"{roots} have no parent joint; a URDF has exactly one root link (connect the "
                               "others by joints)")
    order: list[_Joint] = []
    todo = [roots[0]]
    children: dict[str, list[_Joint]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j)
    while todo:
        link = todo.pop()
        for j in reversed(children.get(link, [])):
            order.append(j)
            todo.append(j.child)
    if len(order) != len(joints):
        reached = {id(j) for j in order}
        cyc = sorted(j.name for j in joints if id(j) not in reached)
        raise rd.fail(f"joints {cyc}", "form a cycle not connected to the root link")
    return roots[0], order


def _lump(parts: list[_Inertial]) -> _Inertial | None:
    """One rigid body from parts in one frame: total mass, centre of mass, parallel-axis inertia."""
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    m = sum(p.mass for p in parts)
    c = sum(p.mass * p.com for p in parts) / m if m > 0 else np.zeros(3)
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - c
        inertia = inertia + p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return _Inertial(m, c, 0.5 * (inertia + inertia.T))


def _merge(root: str, order: list[_Joint], links: dict[str, _Inertial | None]
           ) -> tuple[dict[str, _Inertial | None], list[tuple[_Joint, str, np.ndarray, np.ndarray]]]:
    """Merge fixed joints: the bodies (first link name -> lumped inertial in its frame) and the movable
    joints as (joint, parent body, R0, p0) with the origin in the parent body's frame."""
    body = {root: (root, np.eye(3), np.zeros(3))}        # link -> (body, R, p of the link in the body)
    for j in order:
        b, R, p = body[j.parent]
        if j.kind == "fixed":
            body[j.child] = (b, _snap(R @ j.R0), R @ j.p0 + p)
        else:
            body[j.child] = (j.child, np.eye(3), np.zeros(3))
    parts: dict[str, list[_Inertial]] = {b: [] for b, _, _ in body.values()}
    for link, (b, R, p) in body.items():
        ine = links.get(link)
        if ine is not None:
            parts[b].append(_Inertial(ine.mass, R @ ine.com + p, R @ ine.inertia @ R.T) if link != b else ine)
    moving = []
    for j in order:
        if j.kind != "fixed":
            b, R, p = body[j.parent]
            moving.append((j, b, _snap(R @ j.R0), R @ j.p0 + p))
    return {b: _lump(ps) for b, ps in parts.items()}, moving


def _rotation(axis: np.ndarray, q: ca.SX) -> ca.SX:
    """Rodrigues: :math:`a a^T + (1 - a a^T)\\cos q + [a]_\\times \\sin q`, zero terms left out."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    aa = np.outer(axis, axis)
    c, s = ca.cos(q), ca.sin(q)
    R = ca.SX(3, 3)
    for i in range(3):
        for k in range(3):
            R[i, k] = aa[i, k] + ((1.0 if i == k else 0.0) - aa[i, k]) * c + K[i, k] * s
    return R


def _param(stem: str, taken: set[str]) -> str:
    """An identifier ``stem`` (non-identifier characters -> '_'), made unique among ``taken``."""
    base = re.sub(r"[^0-9A-Za-z_]", "_", stem)
    nm, k = base, 2
    while nm in taken:
        nm, k = f"{base}_{k}", k + 1
    taken.add(nm)
    return nm


def _check_gravity(where: str, gravity: Sequence[float]) -> np.ndarray:
    try:
        g = np.array([float(v) for v in gravity], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise PlantDefinitionError(f"{where}: gravity={gravity!r} must be three real numbers") from None
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise PlantDefinitionError(f"{where}: gravity={gravity!r} must be three finite real numbers")
    return g


@dataclass(frozen=True, eq=False)
class UrdfModel:
    """The Lagrangian of a URDF tree: the ingredients :meth:`Plant.from_lagrangian` derives M and N from.

    Attributes
    ----------
    q, dq : casadi.SX (n, 1)
        The coordinates (the movable joints in file order, named as the joints) and their velocities
        ``d<joint>``.
    T, V : casadi.SX (1, 1)
        Kinetic and potential energy of the module docstring, symbolic in q, dq and the parameters.
    D : casadi.SX (1, 1) or None
        The Rayleigh dissipation :math:`\\sum_j \\tfrac12 b_j\\dot q_j^2`; None when no joint has damping.
    params : dict of str to float
        The parameters ``m_<link>`` (kg), ``b_<joint>`` and ``g`` (m/s^2) with their values from the file.
    names : tuple of str
        The coordinate names (the movable joints), in coordinate order.
    units : dict of str to str
        Coordinate name -> ``"rad"`` (revolute, continuous) or ``"m"`` (prismatic).
    actuated : tuple of str
        The joints that carry an actuator, as given (each checked to be a movable joint).
    name : str
        The plant's name: the one given, else the ``<robot name>`` made an identifier.
    source : str
        Where the model came from (``URDF <path> (robot '<name>')``), for printouts.
    where : str
        The file name, which prefixes every refusal.
    """

    q: ca.SX
    dq: ca.SX
    T: ca.SX
    V: ca.SX
    D: ca.SX | None
    params: dict[str, float]
    names: tuple[str, ...]
    units: dict[str, str]
    actuated: tuple[str, ...]
    name: str
    source: str
    where: str


def read_urdf(path: os.PathLike | str, *, actuated: Sequence[str], gravity: Sequence[float] = STANDARD_GRAVITY,
              name: str | None = None, friction: str = "refuse") -> UrdfModel:
    """The Lagrangian of a URDF robot description (conventions and the Lagrangian: the module docstring).

    :meth:`lmict.symbolic.model.plant.Plant.from_urdf` derives the plant from it.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file (at most :data:`MAX_BYTES`; no DTD, no entities).
    actuated : sequence of str
        Names of the joints that carry an actuator (the rows of :math:`\\bar E`).
    gravity : three floats
        The gravity vector in the world (root link) frame, m/s^2; its norm becomes the parameter ``g``.
    name : str, optional
        The plant's name (an identifier); default the ``<robot name>``, made an identifier.
    friction : {"refuse", "ignore"}
        What to do with a nonzero ``<dynamics friction>`` (Coulomb friction, not modelled): refuse the file,
        or drop the friction (logged) and keep the viscous damping.

    Returns
    -------
    UrdfModel
        Coordinates = the movable joints in file order, parameters ``m_<link>``, ``b_<joint>``, ``g``.

    Raises
    ------
    PlantDefinitionError
        The file is unreadable, too large, not well-formed, has a DTD or entities, or describes no model
        lmict reads (the message names the file and the element); or the arguments are malformed.
    ProblemSizeError
        The file has more than :data:`MAX_MOVABLE` movable joints.
    """
    where, gvec = _check_arguments(path, actuated, gravity, friction)
    rd = _Reader(where)
    robot = _read(where, path)
    links, joints = _elements(rd, robot)
    root, order = _tree(rd, links, joints)
    movable = _movable(rd, joints, actuated, friction)
    names = tuple(j.name for j in movable)
    bodies, moving = _merge(root, order, links)
    q, dq, T, V, D, params = _lagrangian(root, names, bodies, moving, gvec)
    return UrdfModel(q=q, dq=dq, T=T, V=V, D=None if D.is_zero() else D, params=params, names=names,
                     units={nm: _UNITS[j.kind] for nm, j in zip(names, movable, strict=True)},
                     actuated=tuple(actuated),
                     name=name if name is not None else _plant_name(robot.get("name"), where),
                     source=f"URDF {where} (robot {robot.get('name')!r})", where=where)


def _check_arguments(path: os.PathLike | str, actuated: Sequence[str], gravity: Sequence[float],
                     friction: str) -> tuple[str, np.ndarray]:
    """The file name as text and the gravity vector, once the arguments are checked."""
    try:
        where = os.fspath(path)
    except TypeError:
        raise PlantDefinitionError(f"path must be a file name, got {type(path).__name__}") from None
    where = where.decode(errors="replace") if isinstance(where, bytes) else where
    if friction not in ("refuse", "ignore"):
        raise PlantDefinitionError(f"{where}: friction={friction!r} must be 'refuse' or 'ignore'")
    if isinstance(actuated, (str, bytes)) or not isinstance(actuated, Sequence) or \
            not all(isinstance(a, str) for a in actuated):
        raise PlantDefinitionError(f"{where}: actuated must be a list of joint names, got {actuated!r}")
    return where, _check_gravity(where, gravity)


def _elements(rd: _Reader, robot: Any) -> tuple[dict[str, _Inertial | None], list[_Joint]]:
    """The links (name -> inertial, None when massless) and the joints of ``<robot>``, in file order."""
    links: dict[str, _Inertial | None] = {}
    joints: list[_Joint] = []
    seen: set[str] = set()
    for el in robot:
        if _tag(el) == "link":
            nm = rd.name(el, "link")
            if nm in links:
                raise rd.fail(f"link {nm!r}", "is declared twice")
            links[nm] = rd.inertial(el, nm)
        elif _tag(el) == "joint":
            j = rd.joint(el)
            if j.name in seen:
                raise rd.fail(f"joint {j.name!r}", "is declared twice")
            seen.add(j.name)
            joints.append(j)
    if not links:
        raise rd.fail("<robot>", "declares no link")
    return links, joints


def _movable(rd: _Reader, joints: list[_Joint], actuated: Sequence[str], friction: str) -> list[_Joint]:
    """The movable joints in file order (the coordinates), checked: names, friction, count, actuated."""
    where = rd.where
    movable = [j for j in joints if j.kind != "fixed"]
    names = [j.name for j in movable]
    for j in movable:
        if not (j.name.isidentifier() and j.name.isascii()):
            hint = re.sub(r"[^0-9A-Za-z_]", "_", j.name)
            hint = hint if hint[:1].isalpha() or hint[:1] == "_" else f"j_{hint}"
            raise rd.fail(f"joint {j.name!r}", f"its name is a coordinate name and must be an ASCII identifier "
                                               f"(letters, digits, _); rename the joint in the file, e.g. {hint!r}")
        if j.friction != 0.0:
            if friction == "refuse":
                raise rd.fail(f"joint {j.name!r} <dynamics friction>",
                              f"Coulomb friction {j.friction:g} is not modelled by lmict (a discontinuous "
                              "sign(dq) term); pass friction='ignore' to drop it (the damping is kept)")
            log.info("%s: joint %r: Coulomb friction %g dropped (friction='ignore')", where, j.name, j.friction)
    if len(movable) < 2:
        raise rd.fail("joints", f"the movable joints are {names}; an underactuated plant needs at least two")
    if len(movable) > MAX_MOVABLE:
        raise ProblemSizeError(f"{where}: {len(movable)} movable joints {names}; lmict's symbolic derivation "
                               f"handles at most {MAX_MOVABLE} (its cost grows exponentially with the chain: 5 "
                               "joints take about a minute). Fix the joints that do not move in the task "
                               "(type=\"fixed\" in the file), or write the plant's Lagrangian (Plant.from_lagrangian)")
    for a in actuated:
        if a not in names:
            what = "a fixed joint" if any(j.name == a for j in joints) else "not a joint of the file"
            raise PlantDefinitionError(f"{where}: actuated joint {a!r} is {what}; the movable joints are {names}")
    return movable


def _lagrangian(root: str, names: Sequence[str], bodies: dict[str, _Inertial | None],
                moving: list[tuple[_Joint, str, np.ndarray, np.ndarray]], gvec: np.ndarray
                ) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX, dict[str, float]]:
    """(q, dq, T, V, D, parameters) of the module docstring, walking the bodies from the root outwards."""
    q = ca.vertcat(*[ca.SX.sym(nm) for nm in names])
    dq = ca.vertcat(*[ca.SX.sym(f"d{nm}") for nm in names])
    idx = {nm: k for k, nm in enumerate(names)}
    taken = set(names) | {f"d{nm}" for nm in names}
    params: dict[str, float] = {}
    gnorm = float(np.linalg.norm(gvec))
    g_sym = ca.SX.sym(_param("g", taken)) if gnorm > 0 else ca.SX(0)
    if gnorm > 0:
        params[str(g_sym)] = gnorm
    u = _snap(gvec / gnorm) if gnorm > 0 else np.zeros(3)
    pose = {root: (ca.SX.eye(3), ca.SX.zeros(3), ca.SX.zeros(3))}      # body -> (R, p, omega in body frame)
    T, V, D = ca.SX(0), ca.SX(0), ca.SX(0)
    for j, parent, R0, p0 in moving:
        k = idx[j.name]
        pose[j.child] = _child_pose(j, pose[parent], R0, p0, q[k], dq[k])
        if j.damping != 0.0:
            b = ca.SX.sym(_param(f"b_{j.name}", taken))
            params[str(b)] = j.damping
            D = D + 0.5 * b * dq[k] ** 2
        ine = bodies.get(j.child)
        if ine is None:
            continue
        Rb, pbody, wb = pose[j.child]
        if np.any(ine.inertia != 0.0):
            T = T + 0.5 * ca.dot(wb, ca.mtimes(ca.SX(ine.inertia), wb))
        if ine.mass > 0:
            m = ca.SX.sym(_param(f"m_{j.child}", taken))
            params[str(m)] = ine.mass
            pc = pbody + ca.mtimes(Rb, ca.SX(_snap(ine.com)))
            vc = ca.jtimes(pc, q, dq)
            T = T + 0.5 * m * ca.dot(vc, vc)
            if gnorm > 0:
                V = V - m * g_sym * ca.dot(ca.SX(u), pc)
    return q, dq, T, V, D, params


def _child_pose(j: _Joint, parent: tuple[ca.SX, ca.SX, ca.SX], R0: np.ndarray, p0: np.ndarray, qk: ca.SX,
                dqk: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(R, p, omega in the body frame) of the joint's child body from its parent's, moved by the joint."""
    Rp, pp, wp = parent
    RJ = ca.mtimes(Rp, ca.SX(R0))
    pb = pp + ca.mtimes(Rp, ca.SX(p0))
    if j.kind == "prismatic":
        return RJ, pb + ca.mtimes(RJ, ca.SX(j.axis)) * qk, ca.mtimes(ca.SX(R0.T), wp)
    Rj = _rotation(j.axis, qk)
    w = ca.mtimes(Rj.T, ca.mtimes(ca.SX(R0.T), wp)) + ca.SX(j.axis) * dqk
    return ca.mtimes(RJ, Rj), pb, w


def _plant_name(robot_name: str | None, where: str) -> str:
    """An identifier from the ``<robot name>`` (or the file's stem)."""
    stem = robot_name or os.path.splitext(os.path.basename(where))[0]
    nm = re.sub(r"[^0-9A-Za-z_]", "_", stem)
    return nm if nm[:1].isalpha() or nm[:1] == "_" else f"robot_{nm}"
