"""MuJoCo plant (symosc.sim.plant) vs Pinocchio: mass matrix, bias, kinematics, options."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from symosc.sim.plant import (
    MIN_INERTIAL,
    PlantOptions,
    build_plant,
    joint_mapping,
    mujoco_state_from_pinocchio,
    pinocchio_state_from_mujoco,
    velocity_map,
)

ROBOTS = Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots")))
N_STATES = 50
TOL = 1e-9  # relative; measured ~1e-14


def _lock(model, names):
    ids = [model.getJointId(n) for n in names]
    return pin.buildReducedModel(model, ids, pin.neutral(model))


def panda():
    model = pin.buildModelFromUrdf(str(ROBOTS / "panda_description/urdf/panda.urdf"))
    return _lock(model, ["panda_finger_joint1", "panda_finger_joint2"])


def ur5():
    return pin.buildModelFromUrdf(str(ROBOTS / "ur_description/urdf/ur5_robot.urdf"))


G1_URDF = ROBOTS / "g1_description/urdf/g1_29dof_rev_1_0.urdf"


def g1_free():
    return pin.buildModelFromUrdf(str(G1_URDF), pin.JointModelFreeFlyer())


def g1_legs_locked():
    model = pin.buildModelFromUrdf(str(G1_URDF))
    legs = [n for n in model.names[1:] if any(k in n for k in ("hip", "knee", "ankle"))]
    assert len(legs) == 12
    return _lock(model, legs)


def _link(name, mass=1.0, com="0 0 0.1", inertia=(0.01, 0.02, 0.015, 0.001, -0.002, 0.0005)):
    if mass is None:  # massless link: exercises MIN_INERTIAL padding
        return f'<link name="{name}"/>'
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    return (f'<link name="{name}"><inertial><origin xyz="{com}" rpy="0.1 -0.2 0.3"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" '
            f'ixz="{ixz}" iyz="{iyz}"/></inertial></link>')


def _joint(name, jtype, parent, child, xyz, rpy, axis):
    limit = '<limit lower="-0.5" upper="0.5" effort="20" velocity="2"/>'
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
            f'{"" if jtype == "continuous" else limit}</joint>')


TOY_URDF = "".join([
    '<robot name="toy">', _link("base"), _link("l1", 2.0), _link("l2", None), _link("l3", 0.7),
    _link("l4", 0.4, "0.05 0 0"), _link("l5", 0.3), _link("l6", 0.5, "0 0.1 0"),
    _joint("cont_unaligned", "continuous", "base", "l1", "0 0 0.2", "0 0 0", "0 0.6 0.8"),
    _joint("slide_y", "prismatic", "l1", "l2", "0.1 0 0.3", "0.3 0 0", "0 1 0"),
    _joint("rev_x", "revolute", "l2", "l3", "0 0 0.25", "0 0.4 0", "1 0 0"),
    _joint("cont_z", "continuous", "l3", "l4", "0 0.1 0.2", "0 0 0.5", "0 0 1"),
    _joint("slide_unaligned", "prismatic", "l4", "l5", "0.2 0 0", "0 0 0", "0.7071068 0.7071068 0"),
    _joint("rev_unaligned", "revolute", "l1", "l6", "0 0.2 0.1", "0.2 0.1 0", "0.48 0.6 0.64"),
    "</robot>",
])


def toy():
    return pin.buildModelFromXML(TOY_URDF)


def _random_inertia(rng):
    mass = rng.uniform(0.2, 3.0)
    a, b, c = rng.uniform(0.05, 0.4, 3)  # box dimensions [m]
    moments = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    rot = pin.exp3(rng.normal(size=3))
    return pin.Inertia(mass, rng.normal(scale=0.1, size=3), rot @ np.diag(moments) @ rot.T)


def ball_tree(depth_first=True):
    """Free-flyer root (non-identity placement), ball, continuous and prismatic joints.

    With ``depth_first=False`` the joints are added out of depth-first order, so MuJoCo's
    dof order is a permutation of Pinocchio's (Pinocchio's crba assumes contiguous
    subtrees and is wrong for such a model; rnea is still valid).
    """
    rng = np.random.default_rng(7)
    model = pin.Model()
    specs = [("universe", pin.JointModelFreeFlyer(), "base"), ("base", pin.JointModelSpherical(), "ball"),
             ("ball", pin.JointModelRUBX(), "wheel"), ("base", pin.JointModelRY(), "hip"),
             ("hip", pin.JointModelPZ(), "slider")]
    if not depth_first:
        specs[2], specs[3] = specs[3], specs[2]
    for parent, jmodel, name in specs:
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(scale=0.3, size=3))
        j = model.addJoint(model.getJointId(parent), jmodel, placement, name)
        model.appendBodyToJoint(j, _random_inertia(rng), pin.SE3.Identity())
        model.addBodyFrame(name + "_link", j, pin.SE3.Identity(), 0)
    return model


CASES = {"panda": panda, "ur5": ur5, "g1_free": g1_free, "g1_legs_locked": g1_legs_locked,
         "toy_urdf": toy, "ball_tree": ball_tree}


def _random_state(model, rng):
    lo = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -1.0)
    hi = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, 1.0)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    q = pin.randomConfiguration(model, lo, hi)
    return q, rng.normal(scale=1.5, size=model.nv)


def _bias_acceleration(model, v):
    """Pinocchio acceleration matching qacc = 0 in MuJoCo: a_lin = -ω × v_lin on free flyers."""
    a0 = np.zeros(model.nv)
    for j in range(1, model.njoints):
        if model.joints[j].shortname() == "JointModelFreeFlyer":
            i = model.joints[j].idx_v
            a0[i:i + 3] = -np.cross(v[i + 3:i + 6], v[i:i + 3])
    return a0


def _mass_from_rnea(model, data, q):
    """M column by column from rnea (valid for any joint order)."""
    gravity = model.gravity.linear.copy()
    model.gravity.linear = np.zeros(3)
    zero = np.zeros(model.nv)
    mass = np.column_stack([pin.rnea(model, data, q, zero, e) for e in np.eye(model.nv)])
    model.gravity.linear = gravity
    return mass


def compare(model, mj_model, n=N_STATES, seed=0, crba=True):
    """Max relative errors of M and bias (and kinematics) over n random states."""
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    data, mj_data = model.createData(), mujoco.MjData(mj_model)
    errs = dict(M=0.0, bias=0.0, pose=0.0, vel=0.0, roundtrip=0.0)
    mj_m = np.zeros((mj_model.nv, mj_model.nv))
    body_of = {jm.pin_id: int(mj_model.jnt_bodyid[jm.mj_joint_id]) for jm in joint_mapping(model, mj_model)}
    for _ in range(n):
        q, v = _random_state(model, rng)
        mj_data.qpos[:], mj_data.qvel[:] = mujoco_state_from_pinocchio(model, mj_model, q, v)
        mujoco.mj_forward(mj_model, mj_data)
        mujoco.mj_fullM(mj_model, mj_data, mj_m)
        tmat = velocity_map(model, mj_model, q)
        if crba:
            mass = pin.crba(model, data, q)
            mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle
        else:
            mass = _mass_from_rnea(model, data, q)
        bias = tmat @ pin.rnea(model, data, q, v, _bias_acceleration(model, v))
        errs["M"] = max(errs["M"], np.abs(mj_m - tmat @ mass @ tmat.T).max() / np.abs(mass).max())
        errs["bias"] = max(errs["bias"], np.abs(mj_data.qfrc_bias - bias).max() / np.abs(bias).max())
        # Independent of velocity_map: body poses and local body velocities.
        pin.forwardKinematics(model, data, q, v)
        res = np.zeros(6)
        for j, b in body_of.items():
            pose_err = np.abs(mj_data.xmat[b].reshape(3, 3) - data.oMi[j].rotation).max()
            pose_err = max(pose_err, np.abs(mj_data.xpos[b] - data.oMi[j].translation).max())
            mujoco.mj_objectVelocity(mj_model, mj_data, mujoco.mjtObj.mjOBJ_XBODY, b, res, 1)
            vel = np.concatenate([data.v[j].angular, data.v[j].linear])  # MuJoCo: (ω, v)
            errs["pose"] = max(errs["pose"], pose_err)
            errs["vel"] = max(errs["vel"], np.abs(res - vel).max() / max(1.0, np.abs(vel).max()))
        q2, v2 = pinocchio_state_from_mujoco(model, mj_model, mj_data.qpos, mj_data.qvel)
        rt = max(np.abs(pin.difference(model, q, q2)).max(), np.abs(v2 - v).max())
        errs["roundtrip"] = max(errs["roundtrip"], rt)
    return errs


@pytest.mark.parametrize("name", list(CASES))
def test_mass_matrix_and_bias_match_pinocchio(name):
    model = CASES[name]()
    mj_model = build_plant(model)
    assert mj_model.nv == model.nv
    errs = compare(model, mj_model)
    print(f"\n{name}: nq={model.nq} nv={model.nv} " + " ".join(f"{k}={e:.2e}" for k, e in errs.items()))
    assert errs["M"] < TOL and errs["bias"] < TOL
    assert errs["pose"] < 1e-12 and errs["vel"] < 1e-12 and errs["roundtrip"] < 1e-12


def test_joint_type_coverage_and_massless_padding():
    kinds = {m.joints[j].shortname() for m in (toy(), ball_tree()) for j in range(1, m.njoints)}
    assert kinds == {"JointModelRevoluteUnboundedUnaligned", "JointModelPY", "JointModelRX",
                     "JointModelRUBZ", "JointModelPrismaticUnaligned", "JointModelRevoluteUnaligned",
                     "JointModelFreeFlyer", "JointModelSpherical", "JointModelRUBX",
                     "JointModelRY", "JointModelPZ"}
    mj_model = build_plant(toy())
    body = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "l2")  # massless URDF link
    assert mj_model.body_mass[body] == MIN_INERTIAL
    np.testing.assert_array_equal(mj_model.body_inertia[body], MIN_INERTIAL)
    ball = build_plant(ball_tree())
    assert [ball.actuator(a).name for a in range(3)] == ["ball_x", "ball_y", "ball_z"]


def test_non_depth_first_joint_order_is_permuted():
    model = ball_tree(depth_first=False)
    mj_model = build_plant(model)
    dofadr = [jm.dofadr for jm in joint_mapping(model, mj_model)]
    assert dofadr != sorted(dofadr)  # MuJoCo orders dofs depth-first
    errs = compare(model, mj_model, crba=False)
    print("\nball_tree (non depth-first): " + " ".join(f"{k}={e:.2e}" for k, e in errs.items()))
    assert max(errs.values()) < TOL


def test_fixed_base_mapping_is_identity_and_ctrl_is_tau():
    model = panda()
    mj_model = build_plant(model)
    assert mj_model.nu == model.nv == 7
    for jm in joint_mapping(model, mj_model):
        assert (jm.qposadr, jm.dofadr, jm.actuator_ids) == (jm.idx_q, jm.idx_v, (jm.idx_v,))
    rng = np.random.default_rng(3)
    data, mj_data = model.createData(), mujoco.MjData(mj_model)
    for _ in range(10):
        q, v = _random_state(model, rng)
        tau = rng.normal(scale=5.0, size=model.nv)
        qpos, qvel = mujoco_state_from_pinocchio(model, mj_model, q, v)
        np.testing.assert_array_equal(qpos, q)
        np.testing.assert_array_equal(qvel, v)
        mj_data.qpos[:], mj_data.qvel[:], mj_data.ctrl[:] = q, v, tau
        mujoco.mj_forward(mj_model, mj_data)
        ddq = pin.aba(model, data, q, v, tau)
        assert np.abs(mj_data.qacc - ddq).max() < 1e-9 * max(1.0, np.abs(ddq).max())


def test_free_flyer_has_no_actuators_and_body_names_follow_links():
    model = g1_free()
    mj_model = build_plant(model)
    assert mj_model.nu == model.nv - 6 == 29
    assert mj_model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, "pelvis") == 1
    assert mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, "left_ankle_roll_link") >= 0


def test_actuator_ranges_follow_effort_limits():
    model = panda()
    limits = np.array(model.effortLimit)
    mj_model = build_plant(model, PlantOptions(effort_limits=limits))
    np.testing.assert_array_equal(mj_model.actuator_ctrlrange, np.c_[-limits, limits])
    np.testing.assert_array_equal(mj_model.actuator_forcerange, np.c_[-limits, limits])
    assert mj_model.actuator_ctrllimited.all() and mj_model.actuator_forcelimited.all()
    np.testing.assert_array_equal(mj_model.actuator_gear[:, 0], 1.0)
    unlimited = build_plant(model)
    assert not unlimited.actuator_ctrllimited.any() and not unlimited.actuator_forcelimited.any()
    partial = build_plant(model, PlantOptions(effort_limits=[np.inf] + list(limits[1:])))
    assert not partial.actuator_ctrllimited[0] and partial.actuator_ctrllimited[1:].all()
    # Free-flyer: nv values (base entries ignored) or one per actuator.
    g1 = g1_free()
    per_dof = np.r_[np.full(6, 1e3), np.arange(1.0, 30.0)]
    for lim in (per_dof, per_dof[6:]):
        np.testing.assert_array_equal(build_plant(g1, PlantOptions(effort_limits=lim))
                                      .actuator_ctrlrange[:, 1], np.arange(1.0, 30.0))
    with pytest.raises(ValueError, match="effort_limits"):
        build_plant(model, PlantOptions(effort_limits=limits[:3]))


def test_options_do_not_change_dynamics():
    model = ur5()
    opts = PlantOptions(timestep=0.002, integrator="rk4", joint_damping=np.arange(1.0, 7.0),
                        joint_frictionloss=0.3, gravity=(0.0, 1.0, -3.0), contacts=True)
    mj_model = build_plant(model, opts)
    np.testing.assert_array_equal(mj_model.dof_damping, np.arange(1.0, 7.0))
    np.testing.assert_array_equal(mj_model.dof_frictionloss, 0.3)
    np.testing.assert_array_equal(mj_model.dof_armature, 0.0)
    assert mj_model.opt.timestep == 0.002 and mj_model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert not mj_model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    model.gravity.linear = np.array([0.0, 1.0, -3.0])
    errs = compare(model, mj_model, n=10)
    assert errs["M"] < TOL and errs["bias"] < TOL
    with pytest.raises(ValueError, match="integrator"):
        build_plant(model, PlantOptions(integrator="verlet"))
    with pytest.raises(ValueError, match="joint_damping"):
        build_plant(model, PlantOptions(joint_damping=[1.0, 2.0]))
    g1 = g1_free()  # scalar damping skips the free-flyer base; a ball/free joint needs one value
    assert build_plant(g1, PlantOptions(joint_damping=0.7)).dof_damping.tolist() == [0.0] * 6 + [0.7] * 29
    with pytest.raises(ValueError, match="root_joint"):
        build_plant(g1, PlantOptions(joint_damping=np.arange(35.0)))


@pytest.mark.parametrize("integrator", ["implicitfast", "euler", "rk4"])
def test_panda_zero_torque_steps_without_nan(integrator):
    model = panda()
    mj_model = build_plant(model, PlantOptions(integrator=integrator, joint_damping=0.5))
    assert mj_model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert mj_model.ngeom == 0
    mj_data = mujoco.MjData(mj_model)
    pin.seed(11)
    mj_data.qpos[:], _ = mujoco_state_from_pinocchio(model, mj_model, pin.randomConfiguration(model),
                                                     np.zeros(model.nv))
    for _ in range(1000):
        mujoco.mj_step(mj_model, mj_data)
    assert np.isfinite(mj_data.qpos).all() and np.isfinite(mj_data.qvel).all()
    assert mj_data.time == pytest.approx(1.0)
