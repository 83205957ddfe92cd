"""The recursive route (Newton–Euler, geometric Jacobians, pivoted LU) against the Lagrangian route."""
import casadi as ca
import numpy as np
import pytest

import mm_casadi as mm
from mm_casadi import recursive as rc
from mm_casadi.arms import Inertial, Joint, SerialArm, rpy_matrix
from mm_casadi.arms.family import dh_family_arm, dh_family_rows
from mm_casadi.errors import ModelError
from mm_casadi.model import build_model, random_states
from mm_casadi.outputs import JointCoordinates, PlatformPoint, ToolAngle, WorldPoint, output_map
from mm_casadi.platforms import CarLikePlatform, OmniPlatform, UnicyclePlatform

G = 9.81


def unicycle():
    return UnicyclePlatform(**UnicyclePlatform.default_parameters(), d=0.05)


def odd_arm():
    """Tilted axes that are not x, y or z, a prismatic joint, a fixed base link and tool rotation:
    every branch of the recursion (vendor URDFs look like this)."""
    inertial = lambda m, c: Inertial(m, c, (0.01 * m, 0.0005, -0.0002, 0.012 * m, 0.0001, 0.008 * m))  # noqa: E731
    tilted = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    joints = (
        Joint("j1", "revolute", (0.0, 0.0, 0.1), rpy_matrix((0.0, 0.0, 0.3)), (0, 0, 1), "l1",
              inertial(2.0, (0.01, 0.0, 0.05)), -2.9, 2.9),
        Joint("j2", "prismatic", (0.05, 0.0, 0.2), rpy_matrix((0.2, -0.1, 0.0)), (0, 0, 1), "l2",
              inertial(1.5, (0.0, 0.02, -0.1)), -0.2, 0.3),
        Joint("j3", "revolute", (0.0, 0.1, 0.05), rpy_matrix((np.pi / 2, 0.0, 0.0)), tilted, "l3",
              inertial(1.0, (0.1, 0.0, 0.0)), -2.0, 2.0),
        Joint("j4", "revolute", (0.25, 0.0, 0.0), rpy_matrix((0.0, -np.pi / 2, 0.0)), (0, -1, 0), "l4",
              inertial(0.7, (0.05, 0.01, 0.0)), -2.5, 2.5),
    )
    return SerialArm(joints, tool_xyz=(0.1, 0.0, 0.02), tool_R=rpy_matrix((0.1, 0.2, 0.3)),
                     mount_xyz=(0.2, 0.05, 0.3), mount_R=rpy_matrix((0.0, 0.05, 0.4)),
                     fixed=(("base_link", inertial(3.0, (0.0, 0.0, 0.05))),))


def states(robot, count, seed=0):
    """Random states, the first ones with every joint at a limit, the platform 1 km from the origin."""
    out = list(random_states(robot.arm, robot.n_platform, robot.nz, count, seed=seed))
    limits = robot.arm.joint_limits
    for k, (q, _, _) in enumerate(out):
        q[:2] += 1e3
        if k < 2:
            q[robot.n_platform:] = limits[:, k]
    return out


@pytest.fixture(scope="module")
def odd_pair():
    platform, arm = unicycle(), odd_arm()
    return (build_model("odd", platform, arm, G, route="recursive"),
            build_model("odd", platform, arm, G, route="lagrangian"))


@pytest.mark.parametrize("platform", [
    unicycle(), pytest.param(OmniPlatform(**OmniPlatform.default_parameters()), marks=pytest.mark.slow),
    pytest.param(CarLikePlatform(), marks=pytest.mark.slow)], ids=["unicycle", "omni", "car"])
def test_newton_euler_is_M_qddot_plus_C_qdot_plus_D_of_the_lagrangian(platform, rng):
    arm = odd_arm()
    lag = build_model("ref", platform, arm, G, route="lagrangian")
    q, nq = lag.q, lag.nq
    qd, qdd = ca.SX.sym("qd", nq), ca.SX.sym("qdd", nq)
    tau = ca.Function("tau", [q, qd, qdd], [rc.inverse_dynamics(platform, arm, G, q, qd, qdd)])
    M, C, D = lag.dynamics.M, lag.dynamics.C, lag.dynamics.D
    for q0, _, _ in states(lag, 4):
        a, b = rng.normal(size=nq), rng.normal(size=nq)
        M0, D0 = np.asarray(M(q0)), np.asarray(D(q0)).ravel()
        Cqd = np.asarray(C(q0, a)) @ a
        scale = np.abs(M0).max() + np.abs(D0).max()
        # the three parts separately: M from q̇ = 0 without gravity, C q̇ from q̈ = 0, D at rest
        np.testing.assert_allclose(np.asarray(tau(q0, 0 * a, b)).ravel(), M0 @ b + D0, atol=1e-10 * scale)
        np.testing.assert_allclose(np.asarray(tau(q0, a, 0 * b)).ravel(), Cqd + D0, atol=1e-10 * scale)
        np.testing.assert_allclose(np.asarray(tau(q0, 0 * a, 0 * b)).ravel(), D0, atol=1e-10 * scale)


@pytest.mark.slow
def test_both_routes_agree_on_Q_star_D_star_inverse_and_forward(odd_pair, rng):
    rec, lag = odd_pair
    assert (rec.route, lag.route) == ("recursive", "lagrangian")
    for q0, z0, w0 in states(rec, 4):
        u0 = rng.normal(size=rec.nz)
        for key, args in (("Q_star", (q0,)), ("D_star", (q0,)), ("B_star", (q0,)),
                          ("inverse", (q0, z0, w0)), ("forward", (q0, z0, u0))):
            a = np.concatenate([np.asarray(x).ravel() for x in getattr(rec.dynamics, key).call(list(args))])
            b = np.concatenate([np.asarray(x).ravel() for x in getattr(lag.dynamics, key).call(list(args))])
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()), err_msg=key)


@pytest.mark.slow
def test_payloads_and_symbolic_link_masses_agree_between_routes():
    """Parametric builds on the recursive route: a payload of numbers, and link and payload
    masses and position as symbols (runtime parameters), give the Lagrangian's Q* and inverse
    dynamics at random states and at parameter values away from the nominal ones."""
    from mm_casadi.runtime import PayloadArm
    m2, mp, px = ca.SX.sym("m2"), ca.SX.sym("mp"), ca.SX.sym("px")
    P = ca.vertcat(m2, mp, px)
    cases = {"numbers": (PayloadArm(odd_arm(), 0.7, (0.05, -0.02, 0.03)), ()),
             "symbols": (PayloadArm(odd_arm().with_parameters(mass_l2=m2), mp, (px, -0.02, 0.03)),
                         ((m2, 1.5), (mp, 0.5), (px, 0.05)))}
    for key, (arm, parameters) in cases.items():
        assert rc.supports(arm)
        robots = {route: build_model("p", unicycle(), arm, G, parameters=parameters, route=route)
                  for route in ("recursive", "lagrangian")}
        assert robots["recursive"].route == "recursive"
        fns = {route: ca.Function("f", [r.q, r.z, r.u, P], [r.expr.Q_star, r.dynamics.inverse(r.q, r.z, r.u)])
               for route, r in robots.items()}  # u stands for ż here
        for (q0, z0, w0), p0 in zip(states(robots["lagrangian"], 3), ([1.5, 0.5, 0.05], [0.4, 2.0, -0.3], [3.0, 1.0, 0.2])):
            a, b = ([np.asarray(x).ravel() for x in fns[route](q0, z0, w0, p0)] for route in ("recursive", "lagrangian"))
            for x, y, what in zip(a, b, ("Q_star", "inverse")):
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * max(1.0, np.abs(y).max()), err_msg=f"{key} {what}")


@pytest.mark.slow
def test_the_recursive_route_builds_the_lagrangian_matrices_only_when_asked(odd_pair):
    rec, lag = odd_pair
    assert "M" not in vars(rec.dynamics) and "M" in dir(rec.dynamics)
    q0 = next(iter(states(rec, 1)))[0]
    np.testing.assert_allclose(np.asarray(rec.dynamics.M(q0)), np.asarray(lag.dynamics.M(q0)), atol=1e-12)
    with pytest.raises(AttributeError):
        rec.dynamics.M = None


@pytest.mark.slow
def test_energy_is_conserved_by_the_recursive_plant_without_inputs(odd_pair):
    rec = odd_pair[0]
    ode = ca.Function("ode", [ca.vertcat(rec.q, rec.z)],
                      [ca.vertcat(*rec.dynamics.forward(rec.q, rec.z, ca.DM.zeros(rec.nz)))])
    x0 = np.r_[states(rec, 3)[2][0], 0.5 * np.ones(rec.nz)]
    x = ca.MX.sym("x", x0.size)
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ode(x)}, 0.0, 0.5, {"abstol": 1e-12, "reltol": 1e-12})
    xf = np.asarray(F(x0=x0)["xf"]).ravel()
    E = lambda s: float(rec.dynamics.energy(s[:rec.nq], s[rec.nq:]))  # noqa: E731 (the Lagrangian's T + V)
    assert abs(E(xf) - E(x0)) <= 1e-8 * abs(E(x0))


def _outputs(robot):
    """4 joints: y1 = (X, world yaw of the tool), y2 = (tool point, pitch); 7 joints: y1 = (X, Y),
    y2 = (tool point, yaw, pitch, the last two joints): points, angles and joints in both frames."""
    arm = robot.arm
    if len(arm.joint_names) == 4:
        return output_map(robot, y1=[WorldPoint("tool", axes="X"), ToolAngle("yaw", relative_to="world")],
                          y2=[PlatformPoint("tool"), ToolAngle("pitch", frame="l3")])
    return output_map(robot, y1=[WorldPoint("tool", axes="XY")],
                      y2=[PlatformPoint("tool"), ToolAngle("yaw"), ToolAngle("pitch"),
                          JointCoordinates(arm.joint_names[-2:])])


@pytest.mark.slow
@pytest.mark.parametrize("arm", [odd_arm(), dh_family_arm(7)], ids=["odd", "dh7"])
def test_the_law_y_Phi_and_drift_agree_between_routes(arm, rng):
    platform = unicycle()
    maps = {route: _outputs(build_model("r", platform, arm, G, route=route)) for route in ("recursive", "lagrangian")}
    laws = {k: mm.DecouplingController(out.robot, out, 100.0, 100.0).law_with_gains for k, out in maps.items()}
    ny = maps["recursive"].ny
    for q0, z0, _ in states(maps["recursive"].robot, 4):
        for key in ("y", "Phi", "Phi_dot_z", "margins", "conditions"):
            f = maps["recursive"].functions[key]
            args = [q0, z0][:f.n_in()]
            a = np.concatenate([np.asarray(x).ravel() for x in f.call(args)])
            b = np.concatenate([np.asarray(x).ravel() for x in maps["lagrangian"].functions[key].call(args)])
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()), err_msg=key)
        y0 = np.asarray(maps["lagrangian"].functions["y"](q0)).ravel()
        args = [q0, z0, y0 + 0.1 * rng.normal(size=ny), rng.normal(size=ny), rng.normal(size=ny),
                100 * np.ones(ny), 100 * np.ones(ny)]
        (ua, ma), (ub, mb) = (laws[k](*args) for k in ("recursive", "lagrangian"))
        np.testing.assert_allclose(np.asarray(ua), np.asarray(ub), rtol=1e-10, atol=1e-10)


@pytest.mark.slow
def test_the_recursive_jacobian_is_the_derivative_of_y():
    """Φ z against a central difference of y along q̇ = G_f z (truth independent of both routes)."""
    robot = build_model("r", unicycle(), odd_arm(), G, route="recursive")
    out = _outputs(robot)
    G_f = ca.Function("G", [robot.q], [robot.G_f])
    for q0, z0, _ in states(robot, 3):
        dq = np.asarray(G_f(q0)) @ z0
        h = 1e-6
        fd = (np.asarray(out.functions["y"](q0 + h * dq)) - np.asarray(out.functions["y"](q0 - h * dq))) / (2 * h)
        np.testing.assert_allclose(np.asarray(out.functions["Phi"](q0)) @ z0, fd.ravel(), atol=1e-6)


@pytest.mark.parametrize("n", [1, 4, 6])
def test_lu_solve_and_its_determinant_against_numpy(n, rng):
    A_s, b_s = ca.SX.sym("A", n, n), ca.SX.sym("b", n)
    x, det = rc.lu_solve(A_s, b_s)
    f = ca.Function("lu", [A_s, b_s], [x, det])
    for k in range(5):
        A, b = rng.normal(size=(n, n)), rng.normal(size=n)
        if k == 1 and n > 1:
            A[0, 0] = 0.0  # needs a row swap
        if k == 2 and n > 1:
            A[:, 0] = 1e-12 * A[:, 0]  # tiny column: pivots must be chosen, not taken in order
        x0, d0 = (np.asarray(v).ravel() for v in f(A, b))
        np.testing.assert_allclose(x0, np.linalg.solve(A, b), rtol=1e-9)
        np.testing.assert_allclose(d0, np.linalg.det(A), rtol=1e-9)


def test_lu_solve_pivots_where_elimination_in_order_loses_the_answer():
    """A tiny leading pivot of either sign: in order, 1/1e-17 wipes out the other rows (an error of
    order 1); with the pivot row grown by row additions every multiplier is at most 1."""
    A_s, b_s = ca.SX.sym("A", 4, 4), ca.SX.sym("b", 4)
    f = ca.Function("lu", [A_s, b_s], rc.lu_solve(A_s, b_s))
    rng = np.random.default_rng(7)
    for tiny in (1e-17, -1e-17):
        A, b = rng.normal(size=(4, 4)), rng.normal(size=4)
        A[0, 0] = tiny
        A[1:, 0] = [-0.5, 2.0, -3.0]  # candidates of both signs: the magnitudes must add
        x0, d0 = (np.asarray(v).ravel() for v in f(A, b))
        np.testing.assert_allclose(x0, np.linalg.solve(A, b), rtol=1e-12)
        np.testing.assert_allclose(d0, np.linalg.det(A), rtol=1e-12)


def test_lu_solve_eliminates_unit_rows_exactly_and_keeps_the_sign():
    A_s = ca.SX.sym("A", 4, 4)
    A = ca.SX(A_s)
    A[2, :] = 0
    A[2, 1] = 1  # a joint-coordinate row
    b = ca.SX.sym("b", 4)
    x, det = rc.lu_solve(A, b)
    f = ca.Function("lu", [A_s, b], [x, det])
    rng = np.random.default_rng(3)
    M, rhs = rng.normal(size=(4, 4)), rng.normal(size=4)
    M[2, :] = [0, 1, 0, 0]
    x0, d0 = (np.asarray(v).ravel() for v in f(M, rhs))
    np.testing.assert_allclose(x0, np.linalg.solve(M, rhs), rtol=1e-10)
    np.testing.assert_allclose(d0, np.linalg.det(M), rtol=1e-10)
    assert x0[1] == rhs[2]  # exact: no arithmetic on that row


def test_a_structurally_singular_block_gives_a_zero_determinant():
    A = ca.SX.sym("A", 3, 3)
    A[:, 1] = 0
    x, det = rc.lu_solve(A, ca.SX.sym("b", 3))
    assert det.is_zero()


@pytest.mark.slow
def test_route_choice_is_recorded_and_the_smaller():
    platform = unicycle()
    for n in (2, 5):
        auto = build_model("r", platform, dh_family_arm(n), G)
        rec = build_model("r", platform, dh_family_arm(n), G, route="recursive")
        lag = build_model("r", platform, dh_family_arm(n), G, route="lagrangian")
        size = lambda r: r.dynamics.inverse.n_instructions()  # noqa: E731 (SX operations, cse)
        assert auto.route == ("recursive" if size(rec) < size(lag) else "lagrangian")
        assert auto.route_sizes["recursive"] is not None and auto.route_sizes["reason"]
    paper = mm.paper_robot()
    assert paper.route == "lagrangian" and "SerialArm" in paper.route_sizes["reason"]


def test_bad_routes_are_refused():
    with pytest.raises(ValueError, match="route must be one of"):
        build_model("r", unicycle(), dh_family_arm(2), G, route="fast")
    with pytest.raises(ModelError, match="recursive route needs a SerialArm"):
        build_model("r", unicycle(), mm.paper_robot().arm, G, route="recursive")
    with pytest.raises(ValueError, match="n >= 1"):
        dh_family_rows(0)


@pytest.mark.slow
def test_the_generated_recursive_law_is_the_casadi_law_and_its_manifest_records_the_route(build_dir, rng):
    from mm_casadi.trajectories import DesiredTrajectory
    robot = build_model("rec4", unicycle(), odd_arm(), G)
    out = _outputs(robot)
    ctrl = mm.DecouplingController(robot, out, 100.0, 100.0)
    t = ca.SX.sym("t")
    traj = DesiredTrajectory(t, ca.vertcat(*[0.1 * ca.sin(t + k) for k in range(out.ny)]), "rec4_desired")
    cc = mm.compile_controller(ctrl, traj, build_dir=build_dir)
    assert cc.library.interface["route"]["model"] == "recursive"
    checked = 0
    for q0, z0, _ in states(robot, 40, seed=5):
        margins = np.asarray(out.functions["conditions"](q0, z0)).ravel()
        if np.any(np.abs(margins) < 2 * ctrl.thresholds):
            continue
        y0 = np.asarray(out.functions["y"](q0)).ravel()
        args = (q0, z0, y0 + 0.01 * rng.normal(size=out.ny), rng.normal(size=out.ny), rng.normal(size=out.ny))
        want = np.asarray(ctrl.law(*args)).ravel()
        got = cc.torque(*args)
        assert np.abs(got - want).max() <= 1e-10 * np.abs(want).max()
        checked += 1
    assert checked >= 10


def _gallery():
    return {k: s for k, s in mm.gallery_scenarios().items()}


@pytest.mark.slow
def test_every_gallery_robot_agrees_between_routes_in_the_law_and_the_closed_loop(rng):
    """Every gallery robot: its chosen route against the other one (the paper's RTR has only the
    Lagrangian), on the law at random states and on a short closed loop with the same RK4 steps."""
    from mm_casadi.simulate import simulate
    for key, s in _gallery().items():
        robot = s.robot
        if not rc.supports(robot.arm):
            assert robot.route == "lagrangian", key
            continue
        other = "lagrangian" if robot.route == "recursive" else "recursive"
        twin = build_model(robot.name, robot.platform, robot.arm, robot.gravity, robot.params, route=other)
        out = s.controller.outputs.rebuild(twin)
        law = mm.DecouplingController(twin, out, s.controller.Kp, s.controller.Kd)
        ny = out.ny
        for q0, z0, _ in states(robot, 3, seed=11):
            y0 = np.asarray(out.functions["y"](q0)).ravel()
            args = [q0, z0, y0 + 0.05 * rng.normal(size=ny), rng.normal(size=ny), rng.normal(size=ny)]
            np.testing.assert_allclose(np.asarray(law.law(*args)), np.asarray(s.controller.law(*args)),
                                       rtol=1e-10, atol=1e-10, err_msg=key)
        runs = [simulate(r, c, s.trajectory, 0.2, s.q0, s.z0, method="rk4", dt=2e-3)
                for r, c in ((robot, s.controller), (twin, law))]
        a, b = (np.c_[r.q, r.z] for r in runs)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * max(1.0, np.abs(b).max()), err_msg=key)


@pytest.mark.slow
def test_every_gallery_robot_records_the_smaller_route():
    for key, s in _gallery().items():
        robot = s.robot
        record = robot.route_sizes
        if not rc.supports(robot.arm):
            assert robot.route == "lagrangian" and record["recursive"] is None, key
            continue
        sizes = {route: build_model(robot.name, robot.platform, robot.arm, robot.gravity, robot.params, route=route)
                 .dynamics.inverse.n_instructions() for route in ("recursive", "lagrangian")}
        assert robot.route == min(sizes, key=sizes.get), (key, sizes, record)
        assert record[robot.route] == sizes[robot.route], key
