"""Shared fixtures: the paper's robot, random states, a temporary build dir, closed figures."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import mm_casadi as mm  # noqa: E402


@pytest.fixture(scope="session")
def robot():
    return mm.paper_robot()


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    """A temporary root for compiled builds (one per test module)."""
    return tmp_path_factory.mktemp("builds")


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def random_state(rng, robot, n=None):
    """Random (q, z): angles uniform on [−π, π], the prismatic θ2 within ±0.3 m, z ~ N(0, 1)."""
    shape = (robot.nq,) if n is None else (n, robot.nq)
    q = rng.uniform(-np.pi, np.pi, shape)
    q[..., 6] = rng.uniform(-0.3, 0.3, shape[:-1])  # prismatic θ2 [m]
    z = rng.normal(0.0, 1.0, shape[:-1] + (robot.nz,))
    return q, z


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def comfortably_regular(controller, q, factor=2.0) -> bool:
    """True when every regularity margin of ``controller`` at ``q`` is ``factor``× its threshold."""
    m = controller.outputs.margins(q)
    return all(abs(m[name]) >= factor * t for name, t in zip(controller.outputs.condition_names, controller.thresholds))
