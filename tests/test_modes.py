"""Damped linear modes of the full system: zeta is the damping ratio of the mesh mode."""

import numpy as np
import pytest

from prhts import SystemParams
from prhts.analysis.modes import damped_modes, jacobian


def test_jacobian_of_a_linear_map_is_exact():
    a = np.array([[0.0, 1.0], [-4.0, -0.4]])
    jac = jacobian(lambda y: a @ y, np.array([0.3, -0.2]), np.ones(2))
    np.testing.assert_allclose(jac, a, atol=1e-9)


@pytest.mark.parametrize("zeta", [0.035, 0.07])
def test_mesh_mode_damping_ratio_is_zeta(zeta):
    result = damped_modes(SystemParams().replace(zeta=zeta))
    assert result.n_rigid == 2  # Willis: two rigid-body rotations deflect no mesh
    mode = result.mesh_mode()
    assert abs(mode.omega / result.omega_n - 1.0) < 0.05  # the in-phase sun-mesh mode
    assert abs(mode.zeta / zeta - 1.0) < 0.10
    assert all(m.zeta > 0 for m in result.modes)  # the operating point is stable


def test_other_dampers_barely_touch_the_mesh_mode():
    """With the mesh damping off, the shafts, engine damper and converter give the mesh
    mode almost no damping (their loss factors at mesh frequency are small)."""
    mode = damped_modes(SystemParams().replace(zeta=0.0)).mesh_mode()
    assert mode.zeta < 0.002
