"""URDF files into plants (symbolic/model/urdf.py), checked against pinocchio, an independent rigid-body library
with its own C++ URDF parser (urdfdom) and its own algorithms (CRBA for M, RNEA for the bias forces).

lmict's convention is M(q) q'' + N(q, q') = E tau, N = C(q, q') q' + g(q) + B q', so N equals pinocchio's
``rnea(q, v, 0)`` plus the viscous damping, which pinocchio parses (``model.damping``) but leaves out of
RNEA.  A continuous joint has two configuration entries in pinocchio (cos q, sin q).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from lmict.symbolic.errors import LmictError, PlantDefinitionError
from lmict.symbolic.library import plants
from lmict.symbolic.model.plant import Plant
from lmict.symbolic.model.urdf import MAX_BYTES, read_urdf

DATA = Path(__file__).resolve().parents[1] / "data" / "urdf"

#: file -> actuated joints
ROBOTS = {"acrobot": ["elbow"], "cartpole": ["CartSlider"], "furuta": ["phi"], "arm3": ["shoulder", "elbow"],
          "tree": ["hub_pin", "slide"], "merge_fixed": ["q2"]}
STATES = 50
RTOL = 1e-12

_CACHE: dict[str, Plant] = {}


def load(name: str) -> Plant:
    """Each test file's plant is derived once (the spatial arm takes a few seconds)."""
    if name not in _CACHE:
        _CACHE[name] = Plant.from_urdf(DATA / f"{name}.urdf", actuated=ROBOTS[name])
    return _CACHE[name]


def states(plant: Plant, k: int = STATES, seed: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-math.pi, math.pi, plant.n), rng.uniform(-3.0, 3.0, plant.n)) for _ in range(k)]


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| relative to max |b|."""
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


# ---------------------------------------------------------------------- against pinocchio
class Pinocchio:
    """M and N of pinocchio's model of a URDF, in lmict's coordinate order (joints by name)."""

    def __init__(self, path: Path, names, gravity=None) -> None:
        self.pin = pytest.importorskip("pinocchio", reason="pinocchio (pip package 'pin', a dev dependency) "
                                                          "is not installed")
        self.model = self.pin.buildModelFromUrdf(str(path))
        if gravity is not None:
            self.model.gravity.linear = np.asarray(gravity, float)
        self.data = self.model.createData()
        self.joints = [self.model.joints[self.model.getJointId(nm)] for nm in names]
        assert all(self.model.existJointName(nm) for nm in names)
        assert self.model.nv == len(names)
        self.iv = [j.idx_v for j in self.joints]

    def config(self, q, dq):
        qp, vp = self.pin.neutral(self.model), np.zeros(self.model.nv)
        for j, qi, vi in zip(self.joints, q, dq, strict=True):
            if j.nq == 2:       # continuous joint: (cos q, sin q)
                qp[j.idx_q:j.idx_q + 2] = (math.cos(qi), math.sin(qi))
            else:
                qp[j.idx_q] = qi
            vp[j.idx_v] = vi
        return qp, vp

    def M(self, q) -> np.ndarray:
        qp, _ = self.config(q, np.zeros(len(q)))
        M = self.pin.crba(self.model, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(self.iv, self.iv)]

    def N(self, q, dq) -> np.ndarray:
        qp, vp = self.config(q, dq)
        N = self.pin.rnea(self.model, self.data, qp, vp, np.zeros(self.model.nv)) + self.model.damping * vp
        return N[self.iv]

    def energy(self, q, dq) -> float:
        qp, vp = self.config(q, dq)
        return float(self.pin.computeKineticEnergy(self.model, self.data, qp, vp)
                     + self.pin.computePotentialEnergy(self.model, self.data, qp))


@pytest.mark.parametrize("name", list(ROBOTS))
def test_M_and_N_equal_pinocchio(name):
    plant = load(name)
    ref = Pinocchio(DATA / f"{name}.urdf", plant.names)
    dM = dN = 0.0
    for q, dq in states(plant):
        dM = max(dM, rel(plant.M(q), ref.M(q)))
        dN = max(dN, rel(plant.N(q, dq), ref.N(q, dq)))
    print(f"{name}: max relative difference M {dM:.1e}, N {dN:.1e} over {STATES} states")
    assert dM < RTOL and dN < RTOL


@pytest.mark.parametrize("name", list(ROBOTS))
def test_energy_equals_pinocchio_up_to_a_constant(name):
    plant = load(name)
    ref = Pinocchio(DATA / f"{name}.urdf", plant.names)
    (q0, _), *rest = states(plant, 10, seed=5)
    offset = plant.energy(q0, 0 * q0) - ref.energy(q0, 0 * q0)     # V's zero: pinocchio counts the base too
    for q, dq in rest:
        e = ref.energy(q, dq)
        assert plant.energy(q, dq) - offset == pytest.approx(e, rel=1e-12, abs=1e-12 * (1 + abs(offset)))


def test_a_gravity_vector_of_the_caller_equals_pinocchio_with_it():
    gravity = (0.5, -1.0, -9.0)
    plant = Plant.from_urdf(DATA / "furuta.urdf", actuated=["phi"], gravity=gravity)
    ref = Pinocchio(DATA / "furuta.urdf", plant.names, gravity=gravity)
    assert plant.params["g"] == pytest.approx(math.hypot(*gravity), rel=1e-15)
    for q, dq in states(plant, 20):
        assert rel(plant.N(q, dq), ref.N(q, dq)) < RTOL
    weightless = Plant.from_urdf(DATA / "furuta.urdf", actuated=["phi"], gravity=(0, 0, 0))
    assert "g" not in weightless.params and weightless.V.is_zero()


# ---------------------------------------------------------------------- properties of the derived model
@pytest.mark.parametrize("name", list(ROBOTS))
def test_M_symmetric_positive_definite_and_power_balance(name):
    """M = M' > 0, and along the free motion dH/dt = -dq' B dq (the damping is the only loss)."""
    plant = load(name)
    H = plant.numeric(plant.H)
    dH = ca.Function("dH", [plant.q, plant.dq], [ca.gradient(H, plant.q), ca.gradient(H, plant.dq)])
    b = np.array([plant.params.get(f"b_{nm}", 0.0) for nm in plant.names])
    for q, dq in states(plant, 20):
        M = plant.M(q)
        assert np.array_equal(M, M.T) or rel(M, M.T) < 1e-15
        assert np.linalg.eigvalsh(M)[0] > 0
        ddq = plant.forward_dynamics(q, dq, np.zeros(plant.m))
        hq, hdq = (np.array(v, float).ravel() for v in dH(q, dq))
        assert hq @ dq + hdq @ ddq == pytest.approx(-(b * dq) @ dq, rel=1e-9, abs=1e-9)


def test_coordinates_units_and_parameters():
    plant = load("cartpole")
    assert plant.names == ("CartSlider", "PolePin") and plant.name == "CartPole"
    assert plant.units.of("CartSlider") == "m" and plant.units.of("PolePin") == "rad"
    assert plant.params == {"b_CartSlider": 0.05, "b_PolePin": 0.01, "g": 9.81, "m_Cart": 10.0, "m_Pole": 1.0}
    assert plant.actuated == (0,) and "cartpole.urdf" in plant.source
    arm = load("arm3")          # coordinates: the movable joints in file order; the fixed masses lumped
    assert arm.names == ("yaw", "shoulder", "elbow")
    assert arm.params["m_upper_arm"] == pytest.approx(1.5 + 1.5 + 0.1, rel=1e-15)
    assert {"m_motor", "m_encoder", "m_base_link"}.isdisjoint(arm.params)


def test_with_params_equals_the_file_with_that_mass():
    plant = load("cartpole").with_params(m_Pole=2.5, b_PolePin=0.2)
    text = (DATA / "cartpole.urdf").read_text()
    text = text.replace('<mass value="1.0"/>', '<mass value="2.5"/>').replace('damping="0.01"', 'damping="0.2"')
    edited = _from_text(text, ["CartSlider"])
    for q, dq in states(plant, 10):
        assert rel(plant.M(q), edited.M(q)) < 1e-14 and rel(plant.N(q, dq), edited.N(q, dq)) < 1e-14


def test_the_acrobot_has_drakes_and_spongs_numbers():
    """Drake's acrobot hangs at q = 0 where the library's (Spong's) stands upright: the same M, the gravity
    term of opposite sign (with the library's g = 9.8), and damping 0.1 on both joints."""
    urdf = load("acrobot").with_params(g=9.8)
    lib = plants.acrobot()
    assert urdf.names == ("shoulder", "elbow") and urdf.actuated == (1,)
    assert {urdf.params[k] for k in ("b_shoulder", "b_elbow")} == {0.1}
    for q, dq in states(urdf, 20):
        assert rel(urdf.M(q), lib.M(q)) < 1e-14
        grav = urdf.N(q, 0 * dq)
        assert rel(grav, -lib.N(q, 0 * dq)) < 1e-14
        assert rel(urdf.N(q, dq) - grav - 0.1 * dq, lib.N(q, dq) - lib.N(q, 0 * dq)) < 1e-13


def test_fixed_joint_merge_equals_the_mass_lumped_by_hand():
    merged = load("merge_fixed")
    lumped = Plant.from_urdf(DATA / "merge_lumped.urdf", actuated=["q2"])
    assert merged.params == lumped.params == {"g": 9.81, "m_link1": 3.0, "m_link2": 0.5}
    for q, dq in states(merged):
        assert rel(merged.M(q), lumped.M(q)) < 1e-14
        assert rel(merged.N(q, dq), lumped.N(q, dq)) < 1e-14


def test_plant_from_urdf_is_the_lagrangian_of_read_urdf():
    via = Plant.from_urdf(DATA / "furuta.urdf", actuated=["phi"], name="rotary")
    assert via.name == "rotary" and via.names == ("phi", "alpha")
    assert via.fingerprint().split("\n", 1)[1] == load("furuta").fingerprint().split("\n", 1)[1]
    lag = read_urdf(DATA / "furuta.urdf", actuated=["phi"], name="rotary")
    derived = Plant.from_lagrangian(lag.q, lag.dq, lag.T, lag.V, dissipation=lag.D, actuated=list(lag.actuated),
                                    params=lag.params, names=list(lag.names), name=lag.name, units=lag.units,
                                    source=lag.source)
    assert derived.fingerprint() == via.fingerprint() and derived.source == via.source


# ---------------------------------------------------------------------- files as tools ship them
PENDULUM = """<?xml version="1.0"?>
<robot name="pend2">
  {world}
  <link name="base"/>
  <link name="l1">
    <inertial><origin xyz="0 0 -0.5"/><mass value="{m1}"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="0.1"/></inertial>
  </link>
  <link name="l2"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"/>
  </inertial></link>
  <joint name="fix" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="{j1}" type="{kind}"><parent link="{parent}"/><child link="l1"/><axis xyz="{axis}"/>{extra}</joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -1"/>
    <axis xyz="0 1 0"/><dynamics damping="0.1" friction="{friction}"/></joint>
</robot>
"""
OK = {"world": '<link name="world"/>', "m1": "1", "iyy": "0.1", "j1": "j1", "kind": "continuous",
      "parent": "base", "axis": "0 1 0", "extra": "", "friction": "0"}


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _from_text(text: str, actuated, **kw) -> Plant:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        return Plant.from_urdf(_write(Path(d), text), actuated=actuated, **kw)


def test_a_world_link_need_not_be_declared_and_namespaces_are_dropped(tmp_path):
    declared = Plant.from_urdf(_write(tmp_path, PENDULUM.format(**OK), "a.urdf"), actuated=["j2"])
    drake_style = PENDULUM.format(**{**OK, "world": ""}).replace("<robot ", '<robot xmlns="https://drake.mit.edu" ')
    undeclared = Plant.from_urdf(_write(tmp_path, drake_style, "b.urdf"), actuated=["j2"])
    q, dq = np.array([0.3, -0.4]), np.array([1.0, 2.0])
    assert np.array_equal(declared.M(q), undeclared.M(q)) and np.array_equal(declared.N(q, dq), undeclared.N(q, dq))


def test_coulomb_friction_is_refused_by_name_unless_ignored(tmp_path):
    path = _write(tmp_path, PENDULUM.format(**{**OK, "friction": "0.3"}))
    with pytest.raises(PlantDefinitionError, match=r"joint 'j2' <dynamics friction>.*Coulomb.*friction='ignore'"):
        Plant.from_urdf(path, actuated=["j2"])
    ignored = Plant.from_urdf(path, actuated=["j2"], friction="ignore")
    plain = Plant.from_urdf(_write(tmp_path, PENDULUM.format(**OK), "plain.urdf"), actuated=["j2"])
    q, dq = np.array([0.3, -0.4]), np.array([1.0, 2.0])
    assert np.array_equal(ignored.N(q, dq), plain.N(q, dq))
    with pytest.raises(PlantDefinitionError, match="friction='smooth' must be 'refuse' or 'ignore'"):
        Plant.from_urdf(path, actuated=["j2"], friction="smooth")


BOMB = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
]>
<robot name="&lol4;"><link name="a"/></robot>
"""
EXTERNAL = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<robot name="x"><link name="&secret;"/></robot>
"""
DTD_ONLY = """<?xml version="1.0"?>
<!DOCTYPE robot SYSTEM "http://example.invalid/urdf.dtd">
<robot name="x"><link name="a"/></robot>
"""


def _sub(**kw) -> str:
    return PENDULUM.format(**{**OK, **kw})


HOSTILE = {
    "nan mass": (_sub(m1="NaN"), r"link 'l1' <inertial> <mass value>: 'NaN' is not finite"),
    "inf mass": (_sub(m1="inf"), r"link 'l1' <inertial> <mass value>: 'inf' is not finite"),
    "1e308 mass": (_sub(m1="1e308"), r"link 'l1' <inertial> <mass value>: 1e308 is beyond 1e\+09"),
    "negative mass": (_sub(m1="-1"), r"link 'l1' <inertial> <mass value>: the mass -1 is negative"),
    "text mass": (_sub(m1="heavy"), r"<mass value>: 'heavy' is not a number"),
    "xacro": (_sub(m1="${m}"), r"<mass value>: '\$\{m\}' is an unexpanded xacro expression"),
    "underscore": (_sub(m1="1_0"), r"<mass value>: '1_0' is not a number"),
    "unicode digit": (_sub(m1="\u0661"), r"<mass value>: '\u0661' is not a number"),
    "inertia not psd": (_sub(iyy="-0.1"), r"link 'l1' <inertial> <inertia>: .*not positive semi-definite"),
    "zero axis": (_sub(axis="0 0 0"), r"joint 'j1' <axis xyz>: the axis is zero"),
    "short axis": (_sub(axis="0 1"), r"joint 'j1' <axis xyz>: '0 1' must be 3 numbers"),
    "missing parent": (_sub(parent="nowhere"), r"joint 'j1' <parent link>: link 'nowhere' does not exist"),
    "self loop": (_sub(parent="l1"), r"joint 'j1': connects link 'l1' to itself"),
    "floating": (_sub(kind="floating"), r"joint 'j1': is a floating joint"),
    "planar": (_sub(kind="planar"), r"joint 'j1': is a planar joint"),
    "unknown type": (_sub(kind="screw"), r"joint 'j1': has type 'screw'"),
    "mimic": (_sub(extra='<mimic joint="j2" multiplier="1"/>'), r"joint 'j1': is a mimic joint"),
    "non-identifier joint": (_sub(j1="shoulder-pitch"), r"joint 'shoulder-pitch': .*ASCII identifier.*"
                                                        r"'shoulder_pitch'"),
    "negative damping": (_sub(extra='<dynamics damping="-1"/>'), r"joint 'j1' <dynamics damping>: -1 is negative"),
    "cycle": (_sub().replace("</robot>", '<joint name="back" type="fixed"><parent link="l2"/><child link="base"/>'
                                         "</joint></robot>"), r"link 'base' is already the child of joint 'fix'"),
    "closed loop": (_sub().replace('<child link="base"/>', '<child link="l1"/>'),
                    r"link 'l1' is already the child of joint 'fix'"),
    "detached cycle": (_sub().replace("</robot>", '<link name="a"/><link name="b"/><joint name="ab" type="fixed">'
                                                  '<parent link="a"/><child link="b"/></joint><joint name="ba" '
                                                  'type="fixed"><parent link="b"/><child link="a"/></joint></robot>'),
                       r"joints \['ab', 'ba'\]: form a cycle not connected to the root link"),
    "two roots": (_sub().replace("</robot>", '<link name="stray"/></robot>'),
                  r"links: \['world', 'stray'\] have no parent joint"),
    "duplicate link": (_sub().replace("</robot>", '<link name="l2"/></robot>'), r"link 'l2': is declared twice"),
    "duplicate joint": (_sub().replace("</robot>", '<joint name="j2" type="fixed"><parent link="l2"/>'
                                                   '<child link="x"/></joint><link name="x"/></robot>'),
                        r"joint 'j2': is declared twice"),
    "no child": (_sub().replace('<child link="l2"/>', ""), r"joint 'j2': has no <child>"),
    "entity bomb": (BOMB, r"the XML has a DTD, an entity or an external reference"),
    "external entity": (EXTERNAL, r"the XML has a DTD, an entity or an external reference"),
    "dtd": (DTD_ONLY, r"the XML has a DTD, an entity or an external reference"),
    "not xml": ("<robot><link name='a'>", r"not well-formed XML"),
    "not urdf": ("<sdf version='1.6'><model name='a'/></sdf>", r"the root element is <sdf>, not <robot>"),
    "one joint": ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
                  '<parent link="a"/><child link="b"/></joint></robot>', r"needs at least two"),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_hostile_files_are_refused_by_name_with_the_path(tmp_path, case):
    text, pattern = HOSTILE[case]
    path = _write(tmp_path, text)
    with pytest.raises(PlantDefinitionError, match=pattern) as err:
        Plant.from_urdf(path, actuated=["j2"])
    assert str(err.value).startswith(f"{path}: ")
    assert isinstance(err.value, LmictError)


def test_a_huge_file_is_refused_before_parsing(tmp_path):
    path = tmp_path / "huge.urdf"
    with path.open("w") as fh:
        fh.write('<robot name="r">')
        fh.write("<!--" + " " * (MAX_BYTES + 16) + "-->")
        fh.write("</robot>")
    with pytest.raises(PlantDefinitionError, match=r"larger than 10 MB") as err:
        Plant.from_urdf(path, actuated=["j2"])
    assert str(path) in str(err.value)


def test_actuated_names_a_movable_joint(tmp_path):
    path = _write(tmp_path, _sub())
    with pytest.raises(PlantDefinitionError, match=r"actuated joint 'wrist' is not a joint of the file; the movable "
                                                   r"joints are \['j1', 'j2'\]") as err:
        Plant.from_urdf(path, actuated=["wrist"])
    assert str(path) in str(err.value)
    with pytest.raises(PlantDefinitionError, match=r"actuated joint 'fix' is a fixed joint"):
        Plant.from_urdf(path, actuated=["fix"])
    with pytest.raises(PlantDefinitionError, match=r"actuated must be a list of joint names"):
        Plant.from_urdf(path, actuated="j2")
    with pytest.raises(LmictError, match=re.escape(str(path))):     # lmict's own refusal, prefixed
        Plant.from_urdf(path, actuated=[])


def test_bad_arguments_and_missing_files(tmp_path):
    path = _write(tmp_path, _sub())
    with pytest.raises(PlantDefinitionError, match=r"gravity=.* must be three finite real numbers"):
        Plant.from_urdf(path, actuated=["j2"], gravity=(0, 0, math.nan))
    with pytest.raises(PlantDefinitionError, match=r"gravity=.* must be three"):
        Plant.from_urdf(path, actuated=["j2"], gravity=(0, -9.81))
    with pytest.raises(PlantDefinitionError, match=r"no such URDF file"):
        Plant.from_urdf(tmp_path / "missing.urdf", actuated=["j2"])
    with pytest.raises(PlantDefinitionError, match=r"no such URDF file \(or not a regular file\)"):
        Plant.from_urdf(tmp_path, actuated=["j2"])
    with pytest.raises(PlantDefinitionError, match=r"path must be a file name"):
        Plant.from_urdf(3, actuated=["j2"])


def test_a_massless_chain_is_refused_by_lmict_with_the_path(tmp_path):
    text = ('<robot name="r"><link name="a"/><link name="b"/><link name="c"/>'
            '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>'
            '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/></joint></robot>')
    path = _write(tmp_path, text)
    with pytest.raises(LmictError, match=rf"^{re.escape(str(path))}: M of 'r' is not positive definite"):
        Plant.from_urdf(path, actuated=["j2"])


def test_a_chain_longer_than_the_derivation_handles_is_refused_before_it_is_built(tmp_path):
    """Six movable joints in 1.5 kB: the derivation would run for minutes (exponential in the chain); refused by
    name at once, with what to do (found by review: it hung)."""
    from lmict.symbolic.errors import ProblemSizeError
    from lmict.symbolic.model.urdf import MAX_MOVABLE

    n = MAX_MOVABLE + 1
    parts = ['<robot name="chain"><link name="base"/>']
    for i in range(n):
        parts.append(f'<link name="l{i}"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>'
                     '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')
        origin = "" if i == 0 else '<origin xyz="0 0 -1"/>'
        parts.append(f'<joint name="j{i}" type="continuous"><parent link="{"base" if i == 0 else f"l{i - 1}"}"/>'
                     f'<child link="l{i}"/>{origin}<axis xyz="0 1 0"/></joint>')
    path = tmp_path / "chain.urdf"
    path.write_text("".join(parts) + "</robot>")
    with pytest.raises(ProblemSizeError, match=rf"{n} movable joints .* at most {MAX_MOVABLE} .*type=\"fixed\""):
        Plant.from_urdf(path, actuated=["j0"])
