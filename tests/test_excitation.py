"""Mesh excitation: per-planet phasing by angle addition and the stiffness harmonics by
recurrence agree with direct trigonometric evaluation; sequential phasing is balanced."""

import math

import numpy as np
import pytest

from prhts import SystemParams
from prhts import gear_train as gt


def _pack(**changes):
    g = SystemParams().replace(**changes).gear
    return g, g.pack(200.0, 150.0)


@pytest.mark.parametrize("harmonics", [1, 3, 6])
def test_planet_excitation_equals_direct_evaluation(harmonics):
    g, p = _pack(z_sun=19, z_planet=29, mesh_harmonics=harmonics, phase_ring=1.0)
    amp_s, amp_r = g.stiffness_harmonics()
    sun, ring = g.mesh_phases()
    w = p[gt.OMEGA_M]
    for t in np.linspace(0.0, 3.0 * g.mesh_period, 17):
        for n in range(g.n_planets):
            th_s = w * t + 2 * math.pi * sun[n]
            th_r = w * t + g.phase_ring + 2 * math.pi * ring[n]
            k_s = g.k_sp + sum(a * math.cos((h + 1) * th_s) for h, a in enumerate(amp_s))
            k_r = g.k_rp + sum(a * math.cos((h + 1) * th_r) for h, a in enumerate(amp_r))
            dk_s = -w * sum((h + 1) * a * math.sin((h + 1) * th_s) for h, a in enumerate(amp_s))
            direct = (
                k_s,
                k_r,
                g.te_sun * math.cos(th_s),
                g.te_ring * math.cos(th_r),
                -g.te_sun * w * math.sin(th_s),
                -g.te_ring * w * math.sin(th_r),
                dk_s,
            )
            got = gt.excitation(t, p, n)[:7]
            scale = np.array([g.k_sp, g.k_sp, g.te_sun, g.te_sun, g.te_sun * w, g.te_sun * w])
            scale = np.append(scale, g.k_sp * w)
            np.testing.assert_allclose(np.array(got) / scale, np.array(direct) / scale, atol=1e-12)


def test_phasing_follows_tooth_counts():
    g, _ = _pack()  # z_sun = 18 divisible by N = 3: in phase
    assert g.mesh_phases() == ([0.0] * 3, [0.0] * 3)
    g, p = _pack(z_sun=19, z_planet=29)  # z_r = 77: sequential, thirds of a cycle
    sun, ring = g.mesh_phases()
    np.testing.assert_allclose(sorted(sun), [0, 1 / 3, 2 / 3], atol=1e-12)
    np.testing.assert_allclose(sorted(ring), [0, 1 / 3, 2 / 3], atol=1e-12)
    # balanced phasing: the fundamental of the summed sun-mesh stiffness cancels
    for t in np.linspace(0.0, g.mesh_period, 7):
        total = sum(gt.excitation(t, p, n)[0] for n in range(3))
        assert abs(total - 3 * g.k_sp) < 1e-6 * g.k_sp


def test_rectangular_wave_shape():
    """Many harmonics approach the single/double contact wave of the contact ratio."""
    g = SystemParams().replace(mesh_harmonics=8, epsilon=0.1).gear
    ratio = g.contact_ratios()[0]
    assert 1.4 < ratio < 1.8  # standard 20 deg involute, z = 18/27
    amp_s, _ = g.stiffness_harmonics()
    theta = np.linspace(-math.pi, math.pi, 2000, endpoint=False)
    k = g.k_sp + sum(a * np.cos((h + 1) * theta) for h, a in enumerate(amp_s))
    double = np.abs(theta) < math.pi * (ratio - 1) * 0.6  # well inside the double-contact arc
    single = np.abs(theta) > math.pi * (1 - (2 - ratio) * 0.6)
    assert k[double].min() > k[single].max()  # stiffer while two teeth share the load
    assert abs(np.mean(k) - g.k_sp) < 1e-6 * g.k_sp  # the mean stays k_m


def test_negative_stiffness_wave_rejected():
    with pytest.raises(ValueError, match="goes negative"):
        SystemParams().replace(epsilon=0.9, mesh_harmonics=8)
