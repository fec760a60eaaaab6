"""Energy balance of the monolithic model: stored-energy change = integrated net power.

Net power = engine - vehicle load - dissipation (mesh damping, engine damper, shaft
dampers, torus-flow losses) + work of the mesh excitation (time-varying stiffness and
transmission error).  The residual is trapezoid-rule error, O(h^2).
"""

import numpy as np
import pytest

from prhts import SystemParams
from prhts.energy import energy_audit


@pytest.mark.parametrize("omega", [1.1, 1.5], ids=["period-1", "chaotic"])
def test_energy_balance_closes(omega):
    params = SystemParams().replace(Omega=omega)
    coarse = energy_audit(params, periods=50, steps_per_period=64)
    # 64 -> 256 steps: with the mesh entering the backlash every period the trapezoid
    # residual does not shrink monotonically step by step (measured 4.4e-4, 3.0e-4, 4.3e-5 J
    # at 64, 128, 256), but it does over a factor of four
    fine = energy_audit(params, periods=50, steps_per_period=256)
    assert abs(fine.residual()) < 1e-6 * fine.throughput()
    if omega == 1.1:  # smooth enough for the residual to shrink with the step
        assert abs(fine.residual()) < 0.5 * abs(coarse.residual())
    assert np.all(fine.dissipated >= 0.0)


def test_every_power_term_matters():
    audit = energy_audit(SystemParams(), periods=50, steps_per_period=128)
    work = {
        name: abs(np.trapezoid(getattr(audit, name), audit.t))
        for name in ("engine", "load", "dissipated", "excitation")
    }
    # leaving any one term out would break the balance by far more than its residual
    assert min(work.values()) > 1e3 * abs(audit.residual()), work


def test_energy_balance_with_damping_in_contact_only():
    """The clearance-damping option dissipates exactly what its forces do work against."""
    params = SystemParams().replace(Omega=1.1, clearance_damping=0.0)
    audit = energy_audit(params, periods=50, steps_per_period=256)
    assert abs(audit.residual()) < 1e-6 * audit.throughput()
    assert np.all(audit.dissipated >= 0.0)
