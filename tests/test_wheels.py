"""Every platform's wheels roll as their geometry says: under ``q̇_m = G η`` each wheel's contact
point does not slide (a Swedish wheel's rollers free it along its axle only).

The truth is the rigid-body geometry of the bodies the platform itself declares — wheel centre
``p(q)``, orientation ``R(q)``, the contact ``r`` below the centre — not the rows of ``A`` or ``G``:
a sign slip shared by ``A`` and ``G`` keeps ``A G = 0`` and the closed loop exact, and only this
test sees that a wheel rolls the wrong way.
"""
import casadi as ca
import numpy as np
import pytest

from mm_casadi.platforms import CarLikePlatform, OmniPlatform, UnicyclePlatform


def wheel_radius(platform, name):
    return platform.r_f if name in ("wheel_FR", "wheel_FL") else platform.r


PLATFORMS = {
    "unicycle": UnicyclePlatform(**UnicyclePlatform.default_parameters()),
    "unicycle_d": UnicyclePlatform(**{**UnicyclePlatform.default_parameters(), "d": 0.12}),
    "unicycle_d_behind": UnicyclePlatform(**{**UnicyclePlatform.default_parameters(), "d": -0.07}),
    "omni": OmniPlatform(),
    "car_like": CarLikePlatform(),
}


def contact_slip(platform, rng, samples=5):
    """Per sample and wheel: ``(name, slip)``, the contact point's horizontal velocity that the
    wheel's kind forbids, under ``q̇_m = G η`` at random ``q_m``, ``η``."""
    n, m = len(platform.coordinate_names), len(platform.auxiliary_names)
    q, eta = ca.SX.sym("q", n), ca.SX.sym("eta", m)
    qdot = ca.mtimes(platform.kinematics_matrix(q), eta)
    origin = platform.frame(q)[0]
    wheels = [body for body in platform.bodies(q) if body.name.startswith("wheel_")]
    assert wheels, "no wheel bodies"
    slips = []
    for body in wheels:
        R = body.rotation
        Rdot = ca.reshape(ca.jtimes(ca.vec(R), q, qdot), 3, 3)
        W = ca.mtimes(Rdot, R.T)  # world angular velocity, skew form
        omega = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
        contact = ca.jtimes(body.position, q, qdot) + ca.cross(omega, ca.DM([0, 0, -wheel_radius(platform, body.name)]))
        if isinstance(platform, OmniPlatform):  # rollers: free along the radial axle, rolls across it
            radial = body.position - origin
            across = ca.vertcat(-radial[1], radial[0]) / ca.norm_2(radial[:2])
            slip = ca.dot(contact[:2], across)
        else:
            slip = contact[:2]
        slips.append((body.name, ca.Function("slip", [q, eta], [slip])))
    out = []
    for _ in range(samples):
        qv = rng.uniform(-np.pi, np.pi, n)
        if isinstance(platform, CarLikePlatform):
            qv[3] = rng.uniform(-0.5, 0.5)  # steering within its stop
        ev = rng.normal(0.0, 1.0, m)
        out += [(name, np.asarray(f(qv, ev)).ravel()) for name, f in slips]
    return out


@pytest.mark.parametrize("which", list(PLATFORMS))
def test_each_wheel_contact_point_does_not_slide_under_the_kinematics(which, rng):
    for name, slip in contact_slip(PLATFORMS[which], rng):
        np.testing.assert_allclose(slip, 0.0, atol=1e-12, err_msg=f"{which}.{name}")


def test_omni_wheel_positive_spin_drives_its_centre_counter_clockwise():
    """The docstring's rolling constraint ``−sin α_i v_x + cos α_i v_y + R_w ω = r φ̇_i``: a pure
    yaw ``ω > 0`` spins every wheel forward (``φ̇_i = R_w ω / r``), a pure ``v_y`` spins wheel 1
    (at α = 90°) not at all and wheels 2 and 3 oppositely."""
    p = OmniPlatform()
    G = np.asarray(ca.DM(p.kinematics_matrix(ca.DM.zeros(6))))
    np.testing.assert_allclose(G[3:, 2], p.R_w / p.r, rtol=1e-14)
    spins = G[3:, 1] * p.r
    np.testing.assert_allclose(spins, [0.0, -np.sqrt(3) / 2, np.sqrt(3) / 2], atol=1e-14)
