"""Damped linear modes of the whole PRHTS at its operating point.

The monolithic right-hand side is linearised by central finite differences at the static
operating point with the mesh excitation frozen at its mean (epsilon = 0, no transmission
error: time-invariant mean stiffness) and every mesh in contact.  The eigenvalues of that
Jacobian are the damped modes: natural frequency |lambda|, damping ratio -Re(lambda)/|lambda|.

Two directions are excluded, because they are not vibration states there:

* the stator speed while the one-way clutch holds it (a constraint, not a degree of
  freedom: a perturbation either side is not smooth);
* the rigid-body rotations: the gear positions enter the equations only through the mesh
  deflections, so the two-dimensional kernel of the deflection map (Willis' two rigid
  degrees of freedom) gives two exact zero eigenvalues, reported as ``n_rigid``.
"""

from dataclasses import dataclass

import numpy as np

from .. import gear_train as gt
from .. import torque_converter as tc
from ..monolithic import prepare, rhs_compiled
from ..parameters import SystemParams


def frozen_params(params: SystemParams) -> SystemParams:
    """The same system with the excitation frozen at its mean (time-invariant)."""
    return params.replace(epsilon=0.0, te_sun=0.0, te_ring=0.0)


def state_scales(params: SystemParams, y0: np.ndarray) -> np.ndarray:
    """Scale of each state: b and b omega_n for the gear coordinates, else the state's size."""
    g = params.gear
    n = 3 + g.n_planets
    scale = np.maximum(np.abs(y0), 1e-3)
    scale[:n] = g.backlash
    scale[n : 2 * n] = g.backlash * g.omega_n
    return scale


def jacobian(f, y: np.ndarray, scale: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of ``f`` at ``y`` with steps ``rel * scale``."""
    cols = []
    for j in range(y.size):
        h = rel * scale[j]
        up = y.copy()
        dn = y.copy()
        up[j] += h
        dn[j] -= h
        cols.append((f(up) - f(dn)) / (2.0 * h))
    return np.column_stack(cols)


@dataclass
class Mode:
    omega: float  # undamped natural frequency |lambda|, rad/s
    zeta: float  # damping ratio -Re(lambda) / |lambda|
    mesh_share: float  # share of the mode's mesh strain energy in the sun meshes (0..1)
    mesh_energy: float  # mesh strain over (mesh strain + gear kinetic) energy: 0.5 = all in meshes


@dataclass
class ModalResult:
    modes: list  # oscillatory modes (one per complex pair), ascending omega
    real: np.ndarray  # real (overdamped or first-order) eigenvalues, 1/s
    n_rigid: int
    omega_n: float

    def mesh_mode(self) -> Mode:
        """The in-phase sun-mesh mode: the one whose energy is most in the sun meshes."""
        return max(self.modes, key=lambda m: m.mesh_energy * m.mesh_share)


def damped_modes(params: SystemParams | None = None, rigid_tol: float = 1e-6) -> ModalResult:
    """Damped modes of the linearised full system (meshes in contact, mean stiffness)."""
    params = frozen_params(params or SystemParams())
    pg, pc, y0 = prepare(params)
    g = params.gear
    n_gear = gt.n_states(g.n_planets)
    keep = np.ones(y0.size, bool)
    i_st = n_gear + tc.N_ST
    if y0[i_st] == 0.0:
        keep[i_st] = False  # stator held by its one-way clutch
    idx = np.flatnonzero(keep)

    def f(z):
        y = y0.copy()
        y[idx] = z
        return rhs_compiled(0.0, y, pg, pc)[idx]

    scale = state_scales(params, y0)[idx]
    jac = jacobian(f, y0[idx], scale)
    lam, vec = np.linalg.eig(jac)
    w_n = g.omega_n
    rigid = np.abs(lam) < rigid_tol * w_n
    m = 3 + g.n_planets
    ca = pg[gt.COS_A]
    modes = []
    real = []
    pos = {k: i for i, k in enumerate(idx)}
    for k in np.flatnonzero(~rigid):
        if lam[k].imag < 0:
            continue
        if lam[k].imag == 0:
            real.append(lam[k].real)
            continue
        v = vec[:, k]
        q = np.array([v[pos[i]] if i in pos else 0.0 for i in range(m)])
        u = np.array([v[pos[i]] if i in pos else 0.0 for i in range(m, 2 * m)])
        d_s = q[gt.S] - q[gt.C] * ca + q[gt.P1 :]
        d_r = q[gt.R] - q[gt.C] * ca - q[gt.P1 :]
        e_s = g.k_sp * np.sum(np.abs(d_s) ** 2)
        e_r = g.k_rp * np.sum(np.abs(d_r) ** 2)
        masses = pg[[gt.M_C, gt.M_R, gt.M_S]].tolist() + [pg[gt.M_P]] * g.n_planets
        kinetic = float(np.sum(np.asarray(masses) * np.abs(u) ** 2))
        omega = abs(lam[k])
        total = e_s + e_r + kinetic  # mean strain = mean kinetic for an undamped gear mode
        modes.append(
            Mode(
                float(omega),
                float(-lam[k].real / omega),
                float(e_s / (e_s + e_r)) if e_s + e_r > 0 else 0.0,
                float((e_s + e_r) / total) if total > 0 else 0.0,
            )
        )
    modes.sort(key=lambda mo: mo.omega)
    return ModalResult(modes, np.sort(np.array(real)), int(rigid.sum()), w_n)
