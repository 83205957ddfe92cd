"""Start from rest for the car-like platform: a start-up static law regular at ``v = 0``, then the extended law.

The extended law's ``det Φ_m,ext = v x_p / (L cos² β)`` vanishes at rest. The start-up law decouples
instead a point ``P`` a distance ``ℓ`` ahead of the virtual front wheel's steering axis, along the
wheel's heading ``θ + β``:

    P = (x, y) + L (cos θ, sin θ) + ℓ (cos(θ + β), sin(θ + β)),

with the arm's end-effector in the platform frame as ``y2``. With ``θ̇ = v tan β / L``,
``Ṗ = (v / cos β) (cos(θ + β), sin(θ + β)) + ℓ (θ̇ + β̇) (−sin(θ + β), cos(θ + β))``, so the
platform block of Φ in ``(v, β̇)`` has ``det Φ_m = ℓ / cos β``: a static law exists at ``v = 0``
(and everywhere with ``|β| < π/2``).

Its reference is the steerable pre-flight's reference pose (``θ_d``, ``β_d`` along the task,
:func:`~mm_casadi.steerable_preflight`), through ``P_d = (X_d, Y_d) − R(θ_d)(x_pd, y_pd) +
L(cos θ_d, sin θ_d) + ℓ(cos(θ_d + β_d), sin(θ_d + β_d))``, as a quintic spline. The run starts at
rest. :class:`StartupLaw` is the hybrid law (modes ``"startup"``, ``"tracking"``) that
:func:`~mm_casadi.simulate` runs in one call: at the first sample with ``v ≥ v_switch`` (> the
extended law's ``v_min``: hysteresis) the extended law takes over with its integrators set to the
current accelerations ``ż`` of the integrated channels (``v̇``, ``q̈_r``, from the forward dynamics
under the start-up torque): those channels are continuous. The steering acceleration is not an
integrated channel: the extended law commands its own ``β̈``, so ``τ_steer`` (and through ``Q*`` the
other torques) jumps; the result's :attr:`~mm_casadi.results.SimulationResult.switches` report the
jump. At the switch the extended law's third-order closed-form transient from the switching state is
pre-flown (:meth:`StartupLaw.check_switch`: ``v`` must stay above ``v_min`` along it, else the run
is refused there); after the switch every error follows that closed form (no switch back).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..error_dynamics import third_order_error
from ..outputs import Expression, OutputMap, PlatformPoint, output_map
from ..registry import LAWS
from ..validation import as_positive, as_vector
from .base import ControlLaw, Transition
from .extended import ExtendedController
from .static import DecouplingController

__all__ = ["startup_outputs", "startup_reference", "start_from_rest", "reference_pose", "StartupLaw"]


def _require_car(robot):
    platform = robot.platform
    if not hasattr(platform, "L") or robot.q_names[:4] != ("x", "y", "theta", "beta"):
        raise ValueError(f"{robot.name}: the start-up law needs a car-like platform (q_m = x, y, theta, beta, ...), "
                         f"got {type(platform).__name__}")
    return platform


def startup_outputs(robot, ell: float) -> OutputMap:
    """Outputs of the start-up law: ``P`` (``ell`` [m] ahead of the steering axis, world frame) and the
    end-effector in the platform frame; ``det Φ_m = ell / cos β``."""
    L, ell = _require_car(robot).L, as_positive("ell", ell)

    def point(r):
        x, y, theta, beta = (r.q[i] for i in range(4))
        return ca.vertcat(x + L * ca.cos(theta) + ell * ca.cos(theta + beta),
                          y + L * ca.sin(theta) + ell * ca.sin(theta + beta))

    return output_map(robot, y1=Expression(point, ("P_x", "P_y")), y2=PlatformPoint("tool"), name="startup")


def startup_reference(extended, trajectory, t_final: float, ell: float, theta0: float = 0.0, q_r0=None):
    """``(reference, report)``: the start-up outputs' reference from the steerable pre-flight's
    reference pose along ``trajectory`` (a quintic spline on the pre-flight's grid), and the report."""
    from ..regularity.steerable import steerable_preflight
    from ..scenario_file.splines import spline_trajectory

    L = _require_car(extended.robot).L
    report = steerable_preflight(extended, trajectory, t_final, theta0=theta0, q_r0=q_r0, raise_on_singular=True)
    t, yd = report.t, trajectory(report.t)[0]
    th, be = report.theta, report.beta
    c, s = np.cos(th), np.sin(th)
    rear = yd[:, :2] - np.column_stack([c * yd[:, 2] - s * yd[:, 3], s * yd[:, 2] + c * yd[:, 3]])
    P = rear + L * np.column_stack([c, s]) + ell * np.column_stack([np.cos(th + be), np.sin(th + be)])
    return spline_trajectory(t, np.column_stack([P, yd[:, 2:]]), f"{trajectory.name}_startup"), report


@LAWS.register("startup")
@dataclass(frozen=True, eq=False)
class StartupLaw(ControlLaw):
    """Start from rest for a car-like platform: a hybrid law, the start-up static law (mode
    ``"startup"``, regular at ``v = 0``) then the extended law (mode ``"tracking"``).

    Parameters
    ----------
    robot, outputs, K0, K1, K2, policy, v_min
        The extended law's (:class:`~mm_casadi.laws.ExtendedController`): outputs ``(X, Y, x_p,
        y_p, z_p)`` on a car-like platform, gains [1/s³], [1/s²], [1/s].
    ell : float
        Distance of the start-up point ahead of the steering axis [m].
    v_switch : float
        Speed of the switch [m/s], above the extended law's ``v_min`` (hysteresis).
    Kp_startup, Kd_startup : float or array_like
        Gains of the start-up law [1/s², 1/s].
    startup_horizon : float
        Horizon of the start-up reference [s] (its steerable pre-flight): the switch comes at
        the latest then, whatever ``v`` (the post-switch pre-flight refuses a transient that
        would not keep ``v`` above ``v_min``).

    Attributes
    ----------
    extended, startup : ControlLaw
        The two modes' laws; ``outputs``, ``thresholds``, ``symbolic_law`` and ``n_state`` are
        the extended law's (what the result reports on every sample).

    Raises
    ------
    ValueError
        ``v_switch`` not above ``v_min``; a platform that is not car-like; the extended law's refusals.
    """

    robot: object
    outputs: OutputMap
    K0: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    policy: object = None
    v_min: float | None = None
    ell: float = 0.3
    v_switch: float = 0.3
    Kp_startup: object = 4.0
    Kd_startup: object = 4.0
    startup_horizon: float = 5.0
    extended: ExtendedController = field(init=False, repr=False)
    startup: DecouplingController = field(init=False, repr=False)
    thresholds: np.ndarray = field(init=False, repr=False)
    symbolic_law: ca.Function = field(init=False, repr=False)

    parameter_names = ("K0", "K1", "K2")
    error_order = 3
    scenario_options = (("v_min", "v_min"), ("ell", "ell"), ("v_switch", "v_switch"),
                        ("Kp_startup", "Kp_startup"), ("Kd_startup", "Kd_startup"))
    modes = ("startup", "tracking")

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        _require_car(self.robot)
        extended = ExtendedController(self.robot, self.outputs, self.K0, self.K1, self.K2, self.policy, self.v_min)
        v_min, v_switch = extended.threshold("speed"), as_positive("v_switch", self.v_switch)
        if not v_switch > v_min:
            raise ValueError(f"v_switch = {v_switch:g} m/s must be above the extended law's v_min = {v_min:g} m/s "
                             "(the hysteresis between the two laws)")
        set_("startup_horizon", as_positive("startup_horizon", self.startup_horizon))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=UserWarning)  # the start-up gains' overshoot warning, if any
            startup = DecouplingController(self.robot, startup_outputs(self.robot, self.ell), self.Kp_startup,
                                           self.Kd_startup, extended.policy)
        for name, value in (("extended", extended), ("startup", startup), ("outputs", extended.outputs),
                            ("policy", extended.policy), ("thresholds", extended.thresholds),
                            ("symbolic_law", extended.symbolic_law), ("K0", extended.K0), ("K1", extended.K1),
                            ("K2", extended.K2), ("v_switch", v_switch), ("_references", {})):
            set_(name, value)
        set_("transitions", (self._switch(),))

    @property
    def n_state(self) -> int:
        """The extended law's integrators (held at ξ(0) during the start-up)."""
        return self.extended.n_state

    @property
    def state_names(self) -> tuple:
        return self.extended.state_names

    def _switch(self) -> Transition:
        """The switch start-up → tracking: guard ``min(v_switch − v, startup_horizon − t)`` (at
        the latest when the start-up reference ends), reset ``ξ = ż`` of the integrated channels
        under the start-up torque ``u`` (forward dynamics)."""
        robot = self.robot
        q, z, xi, t, u = (ca.SX.sym(n, k) for n, k in (("q", robot.nq), ("z", robot.nz), ("xi", self.n_state),
                                                       ("t", 1), ("u", robot.nz)))
        g = ca.fmin(self.v_switch - z[0], self.startup_horizon - t)
        guard = ca.Function("startup_guard", [q, z, xi, t], [g], ["q", "z", "xi", "t"], ["g"])
        zdot = robot.dynamics.forward(q, z, u)[1]
        reset = ca.Function("startup_reset", [q, z, xi, u], [ca.vertcat(*[zdot[k] for k in self.extended.integrated])],
                            ["q", "z", "xi", "u"], ["xi_reset"])
        return Transition("startup", "tracking", guard, reset)

    def mode_law(self, mode, trajectory, q0) -> tuple:
        """The start-up law on its reference (:func:`startup_reference` from the heading and arm
        joints of ``q0``, over ``startup_horizon``), or the extended law on ``trajectory``."""
        super().mode_law(mode, trajectory, q0)
        if mode == "tracking":
            return self.extended, trajectory
        q0 = as_vector("q0", q0, self.robot.nq)
        key = (id(trajectory), q0.tobytes())
        if key not in self._references:
            self._references.clear()
            self._references[key] = startup_reference(self.extended, trajectory, self.startup_horizon, self.ell,
                                                      float(q0[2]), q0[self.robot.n_platform:])[0]
        return self.startup, self._references[key]

    def poles(self) -> np.ndarray:
        """The tracking mode's poles (the extended law's), (ny, 3) [1/s]."""
        return self.extended.poles()

    def determinants(self, q, z) -> tuple:
        return self.extended.determinants(q, z)

    def check_steps(self, method: str, dt: float) -> None:
        self.extended.check_steps(method, dt)
        self.startup.check_steps(method, dt)

    def preflight(self, trajectory, t_final, q0, z0=None, method="cvodes", dt=1e-3) -> None:
        """The steps of both laws, the task along the extended law's conditions from ``q0``
        (:meth:`ExtendedController.preflight`) and the start-up reference (built here)."""
        self.check_steps(method, dt)
        self.extended.preflight(trajectory, t_final, q0, z0, method, dt)
        self.mode_law("startup", trajectory, q0)

    def check_switch(self, transition, t, q, z, xi, trajectory, t_final) -> None:
        """Pre-flight of the tracking mode from the switching state: the outputs' path
        ``y_d + e`` with ``e`` the extended law's third-order closed form from the switch (``e``,
        ``ė``, ``ë`` there), through :func:`~mm_casadi.steerable_preflight` from the switching
        heading and arm joints: ``v`` must stay above ``v_min`` (and the other conditions hold).

        Raises
        ------
        SingularConfigurationError, SteeringLimitError, UnreachableTargetError
            The transient after the switch leaves the regular set (times from the switch).
        """
        from ..regularity.steerable import steerable_preflight
        from ..scenario_file.splines import spline_trajectory

        ext, rest = self.extended, t_final - t
        if rest <= 0:
            return
        tau = np.linspace(0.0, rest, max(int(np.ceil(rest / 1e-2)), 2) + 1)
        yd, yd_dot, yd_ddot = trajectory(t + tau)
        y, y_dot, y_ddot = (np.asarray(v, float).ravel() for v in ext.derivatives(q, z, xi))
        e = third_order_error(y - yd[0], y_dot - yd_dot[0], y_ddot - yd_ddot[0], ext.K0, ext.K1, ext.K2, tau)
        path = spline_trajectory(tau, yd + e, f"{trajectory.name}_after_switch")
        steerable_preflight(ext, path, rest, theta0=float(q[2]), q_r0=q[self.robot.n_platform:],
                            raise_on_singular=True)

    def closed_form(self, result, trajectory) -> np.ndarray:
        """The errors an exact model must show: NaN in the start-up mode (its errors are the
        start-up outputs'), the extended law's third-order closed form from the switch on."""
        cf = np.full_like(result.e, np.nan)
        if result.mode is not None and np.any(result.mode == self.modes.index("tracking")):
            rows = np.flatnonzero(result.mode == self.modes.index("tracking"))
            cf[rows] = self.extended.closed_form(result.in_mode("tracking"), trajectory)
        return cf


def start_from_rest(extended, trajectory, t_final: float, ell: float = 0.3, v_switch: float = 0.3,
                    Kp=4.0, Kd=4.0, theta0: float = 0.0, q_r0=None, method: str = "rk4", dt: float = 1e-3,
                    startup_horizon: float = 5.0):
    """Run ``extended`` on ``trajectory`` from rest on the reference pose at t = 0: the hybrid
    :class:`StartupLaw` in one :func:`~mm_casadi.simulate` call.

    Parameters
    ----------
    extended : ExtendedController
        On a car-like platform, outputs ``(X, Y, x_p, y_p, z_p)``.
    trajectory : DesiredTrajectory
    t_final : float
        Horizon of the whole run [s].
    ell, v_switch, Kp, Kd, startup_horizon
        Of :class:`StartupLaw` (``Kp``, ``Kd``: the start-up gains).
    theta0, q_r0
        Heading and arm joints of the reference pose at t = 0 (as :func:`steerable_preflight`).
    method, dt
        The integrator (``simulate``'s).

    Returns
    -------
    SimulationResult
        With ``modes``, ``mode`` per sample and ``switches`` (time, torques before and after).

    Raises
    ------
    ValueError
        ``v_switch`` not above ``v_min``.
    SingularConfigurationError, UnreachableTargetError, SteeringLimitError
        From the steerable pre-flight of the task, or of the transient after the switch.
    """
    from ..simulate import simulate

    law = StartupLaw(extended.robot, extended.outputs, extended.K0, extended.K1, extended.K2, extended.policy,
                     None, ell, v_switch, Kp, Kd, startup_horizon)
    q0 = reference_pose(law, trajectory, theta0, q_r0)
    return simulate(law.robot, law, trajectory, t_final, q0, np.zeros(law.robot.nz), method=method, dt=dt)


def reference_pose(law, trajectory, theta0: float = 0.0, q_r0=None) -> np.ndarray:
    """``q0`` on the steerable pre-flight's reference pose at t = 0 (heading ``theta0``, arm
    joints followed from ``q_r0``): the rest start of :func:`start_from_rest`."""
    from ..regularity.steerable import steerable_preflight

    robot = law.robot
    extended = law.extended if isinstance(law, StartupLaw) else law
    report = steerable_preflight(extended, trajectory, 0.1, theta0=theta0, q_r0=q_r0,
                                 raise_on_singular=True)
    yd0 = trajectory(np.array([0.0]))[0][0]
    th0, be0 = report.theta[0], report.beta[0]
    rot = np.array([[np.cos(th0), -np.sin(th0)], [np.sin(th0), np.cos(th0)]])
    q0 = np.zeros(robot.nq)
    q0[:2], q0[2], q0[3] = yd0[:2] - rot @ yd0[2:4], th0, be0
    q0[robot.n_platform:] = report.margins.joints[0]
    return q0
