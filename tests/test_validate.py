"""Model validation (robotfb.robots.validate) against independent computations."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from robotfb.robots import validate
from robotfb.robots.planar2 import Planar2Options

EXAMPLE = Path(__file__).parent.parent / "examples" / "planar2.urdf"


def _min_eig_over_q(p1: float, p2: float, p3: float) -> float:
    """Smallest eigenvalue of planar2's M(q) over a fine grid of q2 (M does not depend on q1),
    M written out here from (60), corrected, independently of the robot's code."""
    c2 = np.cos(np.linspace(-np.pi, np.pi, 2001))
    M = np.empty((c2.size, 2, 2))
    M[:, 0, 0] = p2 + p3 + 2 * p1 * c2
    M[:, 0, 1] = M[:, 1, 0] = p2 + p1 * c2
    M[:, 1, 1] = p2
    return float(np.linalg.eigvalsh(M)[:, 0].min())


@pytest.mark.parametrize("seed", range(40))
def test_planar2_check_agrees_with_the_eigenvalues_of_M(seed):
    rng = np.random.default_rng(seed)
    p1, p2, p3 = rng.uniform(-1, 1), rng.uniform(0.05, 1), rng.uniform(0.05, 1)
    # keep away from the boundary, where the grid's resolution would decide
    if abs(p2 * p3 - p1 * p1) < 1e-3:
        p1 *= 0.9
    positive = _min_eig_over_q(p1, p2, p3) > 0
    opts = Planar2Options(p1=p1, p2=p2, p3=p3)
    if positive:
        validate.check_planar2(opts)
    else:
        with pytest.raises(ValueError, match="p1: M"):
            validate.check_planar2(opts)


def test_planar2_boundary():
    validate.check_planar2(Planar2Options())  # the paper's parameters
    with pytest.raises(ValueError, match=r"p2 p3 > p1\^2"):
        validate.check_planar2(Planar2Options(p1=0.5, p2=0.5, p3=0.5))
    validate.check_planar2(Planar2Options(p1=0.5, p2=0.5, p3=0.5001))


def _cloud_inertia(rng: np.random.Generator, points: int) -> np.ndarray:
    """Rotational inertia about the centre of mass of random point masses (kg m^2)."""
    x = rng.normal(size=(points, 3)) * rng.uniform(0.01, 1, size=3)
    m = rng.uniform(0.1, 2, size=points)
    x = x - (m[:, None] * x).sum(0) / m.sum()
    r2 = (x**2).sum(1)
    return np.einsum("i,ijk->jk", m, r2[:, None, None] * np.eye(3) - x[:, :, None] * x[:, None, :])


@pytest.mark.parametrize("points", [1, 2, 3, 50])
def test_every_real_mass_distribution_passes(points):
    rng = np.random.default_rng(points)
    for _ in range(50):
        validate._check_inertia("l", _cloud_inertia(rng, points))


def test_impossible_inertias_are_refused():
    with pytest.raises(ValueError, match="triangle inequality"):
        validate._check_inertia("l", np.diag([0.01, 0.01, 0.03]))
    with pytest.raises(ValueError, match="positive semi-definite"):
        validate._check_inertia("l", np.diag([-0.01, 0.01, 0.01]))
    rot = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    with pytest.raises(ValueError, match="triangle inequality"):
        validate._check_inertia("l", rot @ np.diag([0.01, 0.02, 0.05]) @ rot.T)
    validate._check_inertia("l", np.diag([0.01, 0.02, 0.03]))  # on the boundary: a flat plate


def test_massless_joint_named():
    M = np.array([[1.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="joint 'b' moves only massless links"):
        validate.check_mass_matrix(M, ["a", "b"], [0.0, 0.0])
    with pytest.raises(ValueError, match="not positive definite"):
        validate.check_mass_matrix(np.ones((2, 2)), ["a", "b"], [0.0, 0.0])
    validate.check_mass_matrix(np.eye(2), ["a", "b"], [0.0, 0.0])


def test_limits():
    validate.check_limits([0.5], [-1.0], [1.0], ["j"], "q0")
    validate.check_limits([5.0], [0.0], [0.0], ["j"], "q0")  # lower == upper: no limits
    with pytest.raises(ValueError, match=r"joint 'j' = 2 is outside its URDF limits \[-1, 1\]"):
        validate.check_limits([2.0], [-1.0], [1.0], ["j"], "q0")


def test_capture_stderr_catches_fd_2(capfd):
    with validate.capture_stderr() as text:
        os.write(2, b"Error:   Inertial: mass [2kg] is not a float\n   at line 380 in link.cpp\n")
    assert capfd.readouterr().err == ""
    assert validate.parser_message("".join(text)) == "Inertial: mass [2kg] is not a float"
    assert validate.parser_message("some note\n") is None


def test_example_urdf_is_valid():
    facts = validate.check_urdf_file(EXAMPLE)
    assert facts.mimic == {}


def test_moving_links():
    from xml.etree import ElementTree

    root = ElementTree.fromstring(EXAMPLE.read_text())
    assert validate._moving_links(root) == {"link1", "link2", "tool"}
