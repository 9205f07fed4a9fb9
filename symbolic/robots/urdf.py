"""Robots from description files: URDF in, a Modern Robotics :class:`~mr_gym.symbolic.robots.Robot` out, and back.

:func:`from_urdf` reads a URDF with `yourdfpy <https://github.com/clemense/yourdfpy>`_ (the ``urdf``
extra; meshes are never loaded) and turns the chain from ``base_link`` to ``tip_link`` into the
book's data (ch 4, 8):

- each revolute, continuous or prismatic joint on the chain becomes a space screw axis ``S_i`` at
  the home configuration (``q = 0``): ``(omega, -omega x p)`` about the joint's axis through its
  origin ``p``, or ``(0, v)`` along it;
- the body that joint moves is its child link together with every link hung from it by a fixed
  joint, and every side branch (a gripper's fingers) locked at zero: masses add, the centre of
  mass is the mass-weighted one, and the inertias are moved to it (parallel axes) and rotated into
  the body's frame. That frame, which ``Mlist`` places, sits at the body's centre of mass with the
  orientation of the joint's child link, so ``G_b = [[I_b, 0], [0, m I]]`` as the book's eq 8.32 has it;
- position, velocity and effort limits become ``q_limits``, ``qd_limits``, ``tau_limits``
  (a continuous joint: a full turn, ``[-pi, pi]``), and ``<dynamics damping>`` the joints' damping;
- the joints' and links' names become :attr:`Robot.joint_names` and :attr:`Robot.link_names`, and ``home`` is
  the zero configuration (a joint whose range excludes 0: the middle of its range).

The file is checked before anything is built (:func:`checked_urdf`), and anything that would give a
different robot from the one the file describes is a ``ValueError`` naming the link or joint: XML that is not
well formed (no recovery: a truncated file is refused, never read as a shorter chain), entity declarations,
duplicate names, names longer than :data:`~mr_gym.symbolic.robots.model.MAX_NAME`, a joint whose parent or
child link is missing, a link with two parents and kinematic loops, numbers that are not finite or not as
many as the attribute takes (an axis of 2 numbers), numbers beyond 1e12 (which would overflow the model's
equations), a negative mass, or mass 0 with inertia. The chain is
walked once per link, and it is logged (logger ``"mr_gym"``, level INFO).

Description data carry round-off (``rpy = pi/2`` leaves ``6e-17`` where a zero is meant), and
every such entry multiplies the size of the symbolic model: entries of the home frames and axes
within :data:`SNAP` (1e-10) of 0 or +-1 are made exactly 0 or +-1. That changes no number by more
than 1e-10, far inside the 1e-9 to which the tests check the result against pinocchio's own model
of the same file. Entries further from 0 (``rpy="1.5708"`` leaves ``3.7e-6``) are data, kept.

:func:`to_urdf` writes a robot back as URDF (a chain of links at the centres of mass), which pinocchio reads
to the same model (:mod:`~mr_gym.symbolic.robots.interop` converts pinocchio models both ways).
"""

from __future__ import annotations

import io
import itertools
import logging
import math
import re
import warnings
from pathlib import Path

import numpy as np

from ..checks import LARGEST
from ..rigid_motions import trans_inv
from .model import MAX_NAME, Robot

__all__ = ["MAX_JOINTS", "SNAP", "checked_urdf", "from_urdf", "relative_frames", "safe_name", "snap", "to_urdf"]

#: entries of home frames and screw axes this close to 0 or +-1 are taken to be exactly that
SNAP = 1e-10
#: the most moving joints :func:`from_urdf` takes on a chain unless ``max_joints`` says more: the symbolic
#: model's cost grows steeply with the joints (a cold environment: 12 s for 7 joints, 15 s for 10, over
#: 9 minutes for 30; docs/results.md, Scaling)
MAX_JOINTS = 16
_MOVING = ("revolute", "continuous", "prismatic")
#: the numeric attributes the model reads, by element (of a ``<joint>``, or a ``<link>``'s ``<inertial>``), and
#: how many numbers each holds
_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
    "limit": dict.fromkeys(("lower", "upper", "effort", "velocity"), 1),
    "dynamics": dict.fromkeys(("damping", "friction"), 1),
    "mimic": dict.fromkeys(("multiplier", "offset"), 1),
}
#: a joint or link named like this at the end of a chain is a gripper's, not the arm's
_GRIPPER = re.compile(r"grip|finger|jaw|claw", re.IGNORECASE)
_LOG = logging.getLogger("mr_gym")


def snap(a):
    """``a`` with its entries within :data:`SNAP` of 0 or +-1 made exactly that."""
    a = np.array(a, dtype=float)
    for target in (0.0, 1.0, -1.0):
        a[np.abs(a - target) < SNAP] = target
    return a


def _parse(source):
    """The root ``<robot>`` element of a URDF (a path or the XML text), parsed strictly: no recovery of broken
    XML, no entities, nothing fetched."""
    from lxml import etree  # yourdfpy's own XML library

    text = str(source)
    is_xml = text.lstrip().startswith("<")
    if not is_xml and not Path(text).is_file():
        raise ValueError(f"source must be a URDF file or its XML text; {text[:80]!r} is neither")
    parser = etree.XMLParser(recover=False, resolve_entities=False, no_network=True, load_dtd=False,
                             remove_blank_text=True, remove_comments=True, remove_pis=True)  # fmt: skip
    try:
        root = etree.fromstring(text.encode(), parser) if is_xml else etree.parse(text, parser).getroot()
    except (etree.XMLSyntaxError, OSError, ValueError) as e:
        raise ValueError(f"cannot read the URDF: it is not well-formed XML ({type(e).__name__}: {e})") from None
    entity = next((e for e in root.iter() if e.tag is etree.Entity), None)
    if entity is not None or root.getroottree().docinfo.internalDTD is not None:
        raise ValueError(f"cannot read the URDF: it declares or uses XML entities ({entity!r}); expand them first")
    if root.tag != "robot":
        raise ValueError(f"cannot read the URDF: its root element is <{root.tag}>, not <robot>")
    return root


def _where(element) -> str:
    """``"joint 'j2'"`` or ``"link 'l1'"``: the named URDF element ``element`` belongs to."""
    while element is not None and element.tag not in ("joint", "link"):
        element = element.getparent()
    return "the robot" if element is None else f"{element.tag} {element.get('name')!r}"


def _check_numbers(element, tags=_NUMBERS):
    """Every numeric attribute the model reads below ``element`` holds as many finite numbers as it should."""
    for child in element:
        for attr, count in tags.get(child.tag, {}).items():
            text = child.get(attr)
            if text is None:
                continue
            try:
                values = [float(x) for x in text.split()]
            except ValueError:
                values = None
            if values is None or len(values) != count or not all(abs(x) <= LARGEST for x in values):
                want = "a finite number" if count == 1 else f"{count} finite numbers"
                want += f" of size at most {LARGEST:g}"
                raise ValueError(f"{_where(child)}: <{child.tag} {attr}={text!r:.80}> must be {want}")


def _check_mass(link):
    """A link's ``<inertial>``: mass not negative, and mass 0 only without inertia (a dummy link)."""
    inertial = link.find("inertial")
    mass = None if inertial is None or inertial.find("mass") is None else inertial.find("mass").get("value")
    if mass is None:
        return
    mass = float(mass)
    inertia = inertial.find("inertia")
    moments = [] if inertia is None else [float(inertia.get(k) or 0.0) for k in _NUMBERS["inertia"]]
    if mass < 0:
        raise ValueError(f"link {link.get('name')!r}: mass {mass:g} is negative")
    if mass == 0 and any(moments):
        raise ValueError(f"link {link.get('name')!r}: mass 0 with a non-zero inertia is no rigid body; give it its "
                         "mass, or no <inertial> (a massless dummy link)")  # fmt: skip


def checked_urdf(source):
    """The URDF's root element after the checks of the module docstring (a ``ValueError`` names the link or
    joint at fault)."""
    root = _parse(source)
    names = {}
    for element in root.iterchildren("link", "joint"):
        name = element.get("name")
        if not name or len(name) > MAX_NAME:
            raise ValueError(f"every {element.tag} needs a name of 1 to {MAX_NAME} characters; got {name!r:.80}")
        if (element.tag, name) in names:
            raise ValueError(f"two {element.tag}s are named {name!r}: names must be distinct")
        names[element.tag, name] = element
    if not any(tag == "link" for tag, _ in names):
        raise ValueError("the URDF has no links")
    if len(root.get("name") or "") > MAX_NAME:
        raise ValueError(f"the robot's name is longer than {MAX_NAME} characters: {root.get('name')!r:.80}...")
    parent_of = {}  # child link -> (joint, parent link)
    for joint in root.iterchildren("joint"):
        _check_numbers(joint)
        ends = []
        for end in ("parent", "child"):
            link = joint.find(end)
            link = None if link is None else link.get("link")
            if ("link", link) not in names:
                raise ValueError(f"joint {joint.get('name')!r}: its {end} link {link!r} is not a link of the URDF")
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            raise ValueError(f"link {child!r} is the child of two joints, {parent_of[child][0]!r} and "
                             f"{joint.get('name')!r}: a kinematic loop, not a tree")  # fmt: skip
        parent_of[child] = (joint.get("name"), parent)
    for start in parent_of:  # each link's way up to its root, visiting each link once
        seen, x = [start], start
        while x in parent_of:
            x = parent_of[x][1]
            if x in seen:
                loop = [parent_of[y][0] for y in seen[seen.index(x) :]]
                raise ValueError(f"the joints {loop} form a kinematic loop through link {x!r}: a URDF is a tree")
            seen.append(x)
    for link in root.iterchildren("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            _check_numbers(inertial)
        _check_mass(link)
    return root


def _load(source):
    """A yourdfpy ``URDF`` of a checked URDF (:func:`checked_urdf`; a path or the XML text)."""
    try:
        import yourdfpy
        from lxml import etree
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError("from_urdf needs yourdfpy: pip install 'mr-gym[urdf]'") from e
    root = checked_urdf(source)
    root.set("name", root.get("name") or "urdf_robot")  # a robot's name is optional here: it labels, no more
    opts = dict(build_scene_graph=False, load_meshes=False, build_collision_scene_graph=False,
                load_collision_meshes=False)  # fmt: skip
    try:
        return yourdfpy.URDF.load(io.BytesIO(etree.tostring(root)), **opts)
    except Exception as e:  # yourdfpy's own errors, of many kinds
        raise ValueError(f"cannot read the URDF ({type(e).__name__}: {e})") from None


def _inertial(link):
    """``(mass, com (3,), inertia about the com in the link frame (3, 3))``; a link without ``<inertial>`` is
    massless."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, float)
    inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, float)
    R = origin[:3, :3]
    return float(inertial.mass), origin[:3, 3].copy(), R @ inertia @ R.T


def _combine(parts):
    """The mass, centre of mass and inertia about it (world frame) of rigidly joined ``(m, c, I)`` parts."""
    m = sum(p[0] for p in parts)
    if m <= 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(p[0] * p[1] for p in parts) / m
    inertia = np.zeros((3, 3))
    for mk, ck, Ik in parts:
        d = ck - c
        inertia += Ik + mk * (d @ d * np.eye(3) - np.outer(d, d))
    return m, c, inertia


def relative_frames(frames, M):
    """``Mlist``: each link frame relative to the previous one (the base's is the identity), then ``M``."""
    chain = [np.eye(4), *frames, M]
    return [trans_inv(a) @ b for a, b in itertools.pairwise(chain)]


def safe_name(name: str) -> str:
    """``name`` made a valid :attr:`Robot.name` (letters, digits, ``_``, ``-``, ``.``)."""
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", name).strip(".") or "urdf_robot"


def from_urdf(source, base_link=None, tip_link=None, gravity=(0.0, 0.0, -9.81), name=None, *,
              max_joints: int = MAX_JOINTS, **robot_kwargs) -> Robot:  # fmt: skip
    """A validated :class:`Robot` of the chain ``base_link`` -> ``tip_link`` of a URDF (a path or the XML text).

    ``base_link`` defaults to the tree's root; ``tip_link`` to its only leaf (a tree with several
    leaves names them in the error, and so does a chain whose last joint is a gripper's, by its name:
    grip, finger, jaw, claw). Fixed joints are merged, side branches locked; ``robot_kwargs``
    (``damping``, ``home``, ``planar``, ...) go to :class:`Robot`. Errors (a ``ValueError``) for: the
    file's defects (:func:`checked_urdf`), mimic, floating or planar joints on the chain, a tip not below
    the base, no moving joint, more than ``max_joints`` (:data:`MAX_JOINTS`) moving joints.
    """
    urdf = _load(source)
    joints = {j.child: j for j in urdf.robot.joints}
    links = {link.name: link for link in urdf.robot.links}
    children: dict = {}
    for j in urdf.robot.joints:
        children.setdefault(j.parent, []).append(j)
    roots = [n for n in links if n not in joints]
    if base_link is None:
        if len(roots) != 1:
            raise ValueError(f"the URDF has {len(roots)} root links {roots}; pass base_link")
        base_link = roots[0]
    for which, link_name in (("base_link", base_link), ("tip_link", tip_link)):
        if link_name is not None and link_name not in links:
            raise ValueError(f"{which} {link_name!r} is not a link of the URDF; its links are {sorted(links)}")

    def below(link_name):  # each link once (checked_urdf refused loops and links with two parents)
        out, todo, seen = [], [link_name], {link_name}
        while todo:
            x = todo.pop()
            out.append(x)
            todo += [j.child for j in children.get(x, []) if j.child not in seen]
            seen.update(j.child for j in children.get(x, []))
        return out

    chosen = tip_link is not None
    if tip_link is None:
        leaves = [x for x in below(base_link) if not children.get(x)]
        if len(leaves) != 1:
            raise ValueError(f"the tree below {base_link!r} has several leaves {sorted(leaves)}; pass tip_link")
        tip_link = leaves[0]
    chain = []  # joints from the base to the tip
    x = tip_link
    while x != base_link:
        if x not in joints or len(chain) > len(joints):
            raise ValueError(f"tip_link {tip_link!r} is not below base_link {base_link!r}")
        chain.append(joints[x])
        x = joints[x].parent
    chain.reverse()
    last = next((j for j in reversed(chain) if j.type in _MOVING), None)
    if not chosen and last is not None and (_GRIPPER.search(last.name) or _GRIPPER.search(last.child)):
        raise ValueError(
            f"the only leaf {tip_link!r} is reached through joint {last.name!r}, a gripper's by its name; pass "
            f"tip_link: {last.parent!r} for the arm without it, or {tip_link!r} to make it an arm joint"
        )
    for j in chain:
        if j.type not in (*_MOVING, "fixed"):
            raise ValueError(f"joint {j.name!r} is {j.type}: only revolute, continuous, prismatic and fixed joints "
                             "make a serial arm")  # fmt: skip
        if j.type in _MOVING and j.mimic is not None:
            raise ValueError(f"joint {j.name!r} mimics {j.mimic.joint!r}: mimic joints on the chain are not supported")
    moving = [j for j in chain if j.type in _MOVING]
    if not moving:
        raise ValueError(f"no revolute, continuous or prismatic joint between {base_link!r} and {tip_link!r}")
    if len(moving) > max_joints:
        raise ValueError(
            f"the chain {base_link!r} -> {tip_link!r} has {len(moving)} moving joints, more than max_joints = "
            f"{max_joints}: its symbolic model would take a long time to derive and compile (over 9 minutes "
            "for 30 joints); pass a nearer tip_link, or a larger max_joints knowingly"
        )

    # home frames of every link below the base (side branches locked at zero)
    home = {base_link: np.eye(4)}
    for x in below(base_link):
        for j in children.get(x, []):
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, float)
            home[j.child] = snap(home[x] @ origin)
    on_chain = {j.child for j in chain} | {base_link}
    # the body each moving joint moves: its child and all hung from it, up to the next moving joint on the chain
    owner = {}  # link -> index of the body (moving joint) it belongs to; -1 is the fixed base
    index = -1
    for x in [base_link] + [j.child for j in chain]:
        if x in joints and joints[x].type in _MOVING and x in on_chain and x != base_link:
            index += 1
        owner[x] = index
    for x in below(base_link):  # off-chain links take the owner of the chain link they hang from
        if x not in owner:
            p = joints[x].parent
            while p not in owner:
                p = joints[p].parent
            owner[x] = owner[p]
    n = len(moving)
    S = np.zeros((6, n))
    limits, speeds, efforts = [], [], []
    for i, j in enumerate(moving):
        T = home[j.child]
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, float)
        if np.linalg.norm(axis) < 1e-12:
            raise ValueError(f"joint {j.name!r} has a zero axis")
        w = snap(T[:3, :3] @ (axis / np.linalg.norm(axis)))
        p = T[:3, 3]
        S[:, i] = np.concatenate([w, -np.cross(w, p)]) if j.type != "prismatic" else np.concatenate([np.zeros(3), w])
        lim = j.limit
        if j.type == "continuous" or lim is None or lim.lower is None or lim.upper is None or lim.lower >= lim.upper:
            if j.type == "prismatic":
                raise ValueError(f"prismatic joint {j.name!r} needs <limit lower=... upper=...>")
            limits.append([-math.pi, math.pi])
        else:
            limits.append([float(lim.lower), float(lim.upper)])
        speeds.append(float(lim.velocity) if lim is not None and lim.velocity else 10.0)
        efforts.append(float(lim.effort) if lim is not None and lim.effort else 10.0)
    S = snap(S)
    frames, Glist = [], []
    for i, j in enumerate(moving):
        parts = []
        for x, k in owner.items():
            if k == i:
                m, c, inertia = _inertial(links[x])
                R = home[x][:3, :3]
                parts.append((m, home[x][:3, :3] @ c + home[x][:3, 3], R @ inertia @ R.T))
        m, c, inertia = _combine(parts)
        R = home[j.child][:3, :3]
        F = np.eye(4)
        F[:3, :3] = R
        F[:3, 3] = c if m > 0 else home[j.child][:3, 3]
        frames.append(snap(F))
        G = np.zeros((6, 6))
        G[:3, :3] = R.T @ inertia @ R
        G[:3, :3] = 0.5 * (G[:3, :3] + G[:3, :3].T)
        G[3:, 3:] = m * np.eye(3)
        Glist.append(G)
    M = home[tip_link]
    Mlist = relative_frames(frames, M)
    name = safe_name(name or urdf.robot.name or "urdf_robot")
    if "damping" not in robot_kwargs:  # the joints' <dynamics damping=...>, where the file gives it
        robot_kwargs["damping"] = [float(j.dynamics.damping or 0.0) if j.dynamics is not None else 0.0 for j in moving]
    lo, hi = np.array(limits).T
    robot_kwargs.setdefault("home", np.where((lo <= 0) & (hi >= 0), 0.0, (lo + hi) / 2))
    robot_kwargs.setdefault("joint_names", [j.name for j in moving])
    robot_kwargs.setdefault("link_names", [j.child for j in moving])
    locked = [j.name for x in below(base_link) for j in children.get(x, []) if j.type in _MOVING and j not in moving]
    _LOG.info("from_urdf %s: chain %r -> %r, joints %s%s", name, base_link, tip_link,
              ", ".join(f"{j.name} ({j.type})" for j in moving),
              f"; side joints locked at 0: {', '.join(locked)}" if locked else "")  # fmt: skip
    try:
        return Robot(name=name, M=M, Slist=S, Mlist=Mlist, Glist=Glist, gravity=gravity, q_limits=limits,
                     qd_limits=speeds, tau_limits=efforts, **robot_kwargs)  # fmt: skip
    except ValueError as e:
        names = ", ".join(f"{i}: {j.child}" for i, j in enumerate(moving))
        raise ValueError(f"the URDF's chain {base_link!r} -> {tip_link!r} is not a valid robot: {e} "
                         f"(bodies {names})") from None  # fmt: skip


def _num(x) -> str:
    return repr(float(x))


def _origin(T) -> str:
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():  # at pitch +-pi/2 SciPy warns of gimbal lock; the angles still give T exactly
        warnings.simplefilter("ignore", UserWarning)
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    return f'<origin xyz="{" ".join(_num(x) for x in T[:3, 3])}" rpy="{" ".join(_num(a) for a in rpy)}"/>'


def to_urdf(robot: Robot) -> str:
    """The robot as URDF text: a chain of links whose frames are the book's link frames (at the centres of
    mass), each joint on its screw axis. pinocchio (or any URDF reader) builds the same dynamics from it."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{robot.name}">', '  <link name="base"/>']
    frames, revolute = robot.link_frames_home, robot.is_revolute
    prev = np.eye(4)
    for i in range(robot.n):
        T = frames[i]
        w, v = robot.Slist[:3, i], robot.Slist[3:, i]
        R = T[:3, :3]
        if revolute[i]:  # the joint frame on the axis at the point nearest the link frame
            q_axis = robot.axis_point(i)
            p = q_axis + ((T[:3, 3] - q_axis) @ w) * w
            axis, kind = R.T @ w, "revolute"
        else:
            p, axis, kind = T[:3, 3], R.T @ v, "prismatic"
        J = np.eye(4)
        J[:3, :3] = R
        J[:3, 3] = p
        G = robot.Glist[i]
        com = R.T @ (T[:3, 3] - p)
        I_b = G[:3, :3]
        lo, hi = robot.q_limits[i]
        lines += [
            f'  <link name="link{i + 1}">',
            "    <inertial>",
            f'      <origin xyz="{" ".join(_num(x) for x in com)}" rpy="0 0 0"/>',
            f'      <mass value="{_num(G[3, 3])}"/>',
            f'      <inertia ixx="{_num(I_b[0, 0])}" ixy="{_num(I_b[0, 1])}" ixz="{_num(I_b[0, 2])}" iyy="{_num(I_b[1, 1])}" '
            f'iyz="{_num(I_b[1, 2])}" izz="{_num(I_b[2, 2])}"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="joint{i + 1}" type="{kind}">',
            f'    <parent link="{"base" if i == 0 else f"link{i}"}"/>',
            f'    <child link="link{i + 1}"/>',
            f"    {_origin(trans_inv(prev) @ J)}",
            f'    <axis xyz="{" ".join(_num(x) for x in axis)}"/>',
            f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" velocity="{_num(robot.qd_limits[i])}" '
            f'effort="{_num(robot.tau_limits[i])}"/>',
            "  </joint>",
        ]
        prev = J
    lines += [
        '  <link name="tip"/>',
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="link{robot.n}"/>',
        '    <child link="tip"/>',
        f"    {_origin(trans_inv(prev) @ robot.M)}",
        "  </joint>",
        "</robot>",
    ]
    return "\n".join(lines) + "\n"
