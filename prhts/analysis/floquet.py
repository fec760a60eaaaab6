"""Periodic orbits of the stroboscopic map, their Floquet multipliers, continuation and
bifurcation points (period doubling, Neimark-Sacker, fold).

The generic part works on any *period map*: a callable ``pmap(Z, periods)`` that advances
a batch of states (rows of ``Z``, in scaled reduced coordinates) by ``periods`` forcing
periods.  :class:`PRHTSMap` is the period map of the monolithic PRHTS (numba RK4, the
reference integrator), :class:`ODEMap` that of any small ODE (tests, examples).

* Orbits: Newton shooting on ``F^k(z) - z = 0`` (k = 1 for P1, 2 for P2).
* Monodromy: central finite differences of ``F^k`` (all 2n perturbed states integrated
  in one batch).  The dead zone of the mesh is continuous, so the flow is continuous and
  piecewise smooth: no saltation matrix is needed, and the finite differences see the
  kinks as they are.
* Multipliers: eigenvalues of the monodromy.  Test functions that change sign at a
  bifurcation: ``det(M + I)`` (period doubling, a real multiplier through -1),
  ``det(M - I)`` (fold, +1), and the bialternate product ``prod_{i<j} (mu_i mu_j - 1)``
  (Neimark-Sacker, a complex pair through |mu| = 1; a real pair with product 1 is
  rejected when the point is classified).
* Continuation: natural-parameter (the previous orbit is the next Newton start); a
  bracketed sign change of a test function is located by bisection.

Reduced coordinates of the PRHTS (see :class:`PRHTSMap`): the gear positions enter the
equations only through the mesh deflections, and the deflection map has a two-dimensional
kernel (Willis' two rigid rotations).  Shifting the state along it commutes with the flow,
so every orbit is a continuum of orbits and the full monodromy has two multipliers exactly
1; an orbit may also drift along the kernel (mean speeds that differ from the reference
rotation).  The map is therefore taken on the quotient: the kernel components are
projected out after each period.  The stator speed is excluded while the one-way clutch
holds it (a constraint; its perturbations die in finite time: multiplier 0).
"""

from dataclasses import dataclass, field

import numba
import numpy as np

from .. import gear_train as gt
from .. import system
from .. import torque_converter as tc
from ..integrator import WORK_ROWS
from ..monolithic import advance, prepare
from ..numerics import REFERENCE_STEPS
from ..parameters import SystemParams
from .modes import state_scales


class FloquetError(RuntimeError):
    """Newton shooting did not converge or a trajectory diverged."""


# --------------------------------------------------------------------------- period maps


@numba.njit(cache=True)
def _advance_batch(states, dt, n_steps, pg, pc):
    """Every row advanced by n_steps reference steps (``monolithic.advance``: each step
    cut at the contact changes inside it, so the map is smooth in the state and
    finite-difference multipliers do not jitter with where a kink falls in a step)."""
    rows, n = states.shape
    work = np.empty((WORK_ROWS, n))
    row = np.empty(system.N_OUTPUTS)
    out = np.empty((1, system.N_OUTPUTS))
    y = np.empty(n)
    for r in range(rows):
        for j in range(n):
            y[j] = states[r, j]
        advance(y, 0.0, dt, n_steps, 0, pg, pc, work, row, out)
        for j in range(n):
            states[r, j] = y[j]


def rigid_kernel(n_planets: int, cos_alpha: float) -> np.ndarray:
    """Orthonormal basis (columns) of the gear positions that deflect no mesh."""
    m = 3 + n_planets
    d = np.zeros((2 * n_planets, m))
    for n in range(n_planets):
        d[n, [gt.S, gt.C, gt.P1 + n]] = 1.0, -cos_alpha, 1.0
        d[n_planets + n, [gt.R, gt.C, gt.P1 + n]] = 1.0, -cos_alpha, -1.0
    _, sv, vt = np.linalg.svd(d)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    return vt[rank:].T


class PRHTSMap:
    """Stroboscopic map of the monolithic PRHTS over whole mesh periods, from t = 0.

    Reduced coordinates ``z = B^T (y / s)``: the state scaled by ``s`` (backlash b for gear
    positions, b omega_n for gear velocities, the operating-point size for the rest), with
    the rigid-body kernel of the gear positions and a held stator removed.
    """

    def __init__(
        self,
        params: SystemParams,
        steps_per_period: int = REFERENCE_STEPS,
        y_template: np.ndarray | None = None,
    ):
        self.params = params
        self.pg, self.pc, y0 = prepare(params)
        self.y_template = np.array(y0 if y_template is None else y_template, float)
        g = params.gear
        m = 3 + g.n_planets
        n = self.y_template.size
        self.scale = state_scales(params, self.y_template)
        keep = np.ones(n, bool)
        self.i_stator = gt.n_states(g.n_planets) + tc.N_ST
        self.stator_held = self.y_template[self.i_stator] == 0.0
        if self.stator_held:
            keep[self.i_stator] = False
        kernel = rigid_kernel(g.n_planets, self.pg[gt.COS_A])
        comp = np.linalg.svd(np.eye(m) - kernel @ kernel.T)[0][:, : m - kernel.shape[1]]
        cols = []
        for j in range(n):
            if j < m:
                continue
            if keep[j]:
                e = np.zeros(n)
                e[j] = 1.0
                cols.append(e)
        pos = np.zeros((n, comp.shape[1]))
        pos[:m] = comp
        self.basis = np.column_stack([pos] + cols)  # n x n_reduced, orthonormal columns
        self.n_rigid = kernel.shape[1]
        self.steps_per_period = steps_per_period
        self.dt = g.mesh_period / steps_per_period

    @property
    def dim(self) -> int:
        return self.basis.shape[1]

    def reduce(self, y: np.ndarray) -> np.ndarray:
        return (np.asarray(y, float) / self.scale) @ self.basis

    def expand(self, z: np.ndarray) -> np.ndarray:
        """Full states from reduced ones (rows); the held stator stays at rest."""
        z = np.atleast_2d(z)
        y = (z @ self.basis.T) * self.scale
        if self.stator_held:
            y[:, self.i_stator] = 0.0
        return y

    def __call__(self, z: np.ndarray, periods: int = 1) -> np.ndarray:
        z = np.atleast_2d(np.asarray(z, float))
        y = np.ascontiguousarray(self.expand(z))
        _advance_batch(y, self.dt, periods * self.steps_per_period, self.pg, self.pc)
        if not np.all(np.isfinite(y)):
            raise FloquetError("trajectory diverged (non-finite state)")
        if self.stator_held and np.any(y[:, self.i_stator] != 0.0):
            # the clutch released somewhere: the excluded direction is live after all
            raise FloquetError("stator left the one-way clutch during the orbit")
        return self.reduce(y)


class ODEMap:
    """Period map of dz/dt = f(t, Z) (vectorised over rows of Z) by fixed-step RK4."""

    def __init__(self, f, period: float, steps_per_period: int = 256):
        self.f = f
        self.period = period
        self.steps = steps_per_period

    @staticmethod
    def reduce(y: np.ndarray) -> np.ndarray:
        return np.asarray(y, float)

    @staticmethod
    def expand(z: np.ndarray) -> np.ndarray:
        return np.atleast_2d(z)

    def __call__(self, z: np.ndarray, periods: int = 1) -> np.ndarray:
        y = np.atleast_2d(np.asarray(z, float)).copy()
        dt = self.period / self.steps
        for i in range(periods * self.steps):
            t = i * dt
            k1 = self.f(t, y)
            k2 = self.f(t + 0.5 * dt, y + 0.5 * dt * k1)
            k3 = self.f(t + 0.5 * dt, y + 0.5 * dt * k2)
            k4 = self.f(t + dt, y + dt * k3)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return y


# --------------------------------------------------------------------------- orbits


def monodromy(pmap, z: np.ndarray, periods: int = 1, h: float = 1e-6):
    """(F^k(z), dF^k/dz) by central differences, all perturbed states in one batch."""
    z = np.asarray(z, float)
    n = z.size
    batch = np.vstack([z, z + h * np.eye(n), z - h * np.eye(n)])
    out = pmap(batch, periods)
    jac = (out[1 : n + 1] - out[n + 1 :]).T / (2.0 * h)
    return out[0], jac


@dataclass
class Orbit:
    """A periodic orbit of the stroboscopic map (period ``periods`` forcing periods)."""

    z: np.ndarray  # reduced state on the orbit at t = 0
    periods: int
    multipliers: np.ndarray  # Floquet multipliers, descending |mu|
    residual: float  # |F^k(z) - z| at convergence
    iterations: int
    monodromy: np.ndarray = field(repr=False, default=None)

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    @property
    def test_functions(self) -> dict:
        return test_functions(self.multipliers)


def shoot(
    pmap,
    z0: np.ndarray,
    periods: int = 1,
    tol: float = 1e-9,
    max_iter: int = 20,
    h: float = 1e-6,
) -> Orbit:
    """Newton shooting for F^k(z) = z from ``z0``; raises FloquetError if it fails."""
    z = np.asarray(z0, float).copy()
    n = z.size
    for it in range(1, max_iter + 1):
        fz, jac = monodromy(pmap, z, periods, h)
        r = fz - z
        res = float(np.max(np.abs(r)))
        if res <= tol:
            mu = np.linalg.eigvals(jac)
            return Orbit(z, periods, mu[np.argsort(-np.abs(mu))], res, it, jac)
        step = np.linalg.solve(jac - np.eye(n), -r)
        # damp very long steps (far from the orbit the Newton step overshoots)
        big = float(np.max(np.abs(step)))
        if big > 1.0:
            step *= 1.0 / big
        z = z + step
    raise FloquetError(
        f"Newton shooting did not converge in {max_iter} iterations (|r| = {res:.2e})"
    )


def test_functions(mu: np.ndarray) -> dict:
    """Real test functions that change sign at period doubling, fold and Neimark-Sacker."""
    mu = np.asarray(mu, complex)
    ns = 1.0
    for i in range(len(mu)):
        for j in range(i + 1, len(mu)):
            ns *= mu[i] * mu[j] - 1.0
    return {
        "PD": float(np.real(np.prod(mu + 1.0))),
        "fold": float(np.real(np.prod(mu - 1.0))),
        "NS": float(np.real(ns)),
    }


def critical_kind(mu: np.ndarray, tol: float = 0.05) -> str:
    """Which multiplier is on the unit circle: 'PD' (-1), 'fold' (+1), 'NS' (complex pair)."""
    mu = np.asarray(mu, complex)
    k = int(np.argmin(np.abs(np.abs(mu) - 1.0)))
    m = mu[k]
    if abs(m.imag) > tol * 0.1 and abs(abs(m) - 1.0) < tol:
        return "NS"
    return "PD" if m.real < 0 else "fold"


# --------------------------------------------------------------------------- continuation


@dataclass
class BranchPoint:
    value: float
    orbit: Orbit
    y: np.ndarray = field(repr=False, default=None)  # full state on the orbit at t = 0


def shoot_from(make_map, value: float, y: np.ndarray, periods: int, **kw) -> BranchPoint:
    # states travel between parameter values as full states: each map has its own scaling
    pmap = make_map(value)
    orbit = shoot(pmap, pmap.reduce(y), periods, **kw)
    return BranchPoint(value, orbit, pmap.expand(orbit.z)[0])


@dataclass
class Bifurcation:
    kind: str  # 'PD', 'NS' or 'fold'
    value: float  # parameter value, located to within ``tol``
    multipliers: np.ndarray  # at the located point
    periods: int  # period of the orbit that bifurcates
    point: BranchPoint = field(repr=False, default=None)  # the nearer bracket end


def continue_branch(
    make_map, values, y0: np.ndarray, periods: int = 1, min_step: float = 1e-4, **kw
) -> list:
    """Natural-parameter continuation: the orbit at each value starts from the previous one.

    ``make_map(value)`` returns the period map at a parameter value; ``y0`` is a full state
    near the orbit at the first value.  Where Newton fails the step is halved (down to
    ``min_step``) and the points in between are added; the branch ends (returning what it
    has) where even that fails, e.g. at a fold, which is then known to ``min_step``.
    """
    points = []
    y = np.asarray(y0, float)
    values = [float(v) for v in values]
    try:
        points.append(shoot_from(make_map, values[0], y, periods, **kw))
    except FloquetError:
        return points
    for target in values[1:]:
        while points[-1].value != target:
            v = target
            while True:
                try:
                    point = shoot_from(make_map, v, points[-1].y, periods, **kw)
                    break
                except FloquetError:
                    step = 0.5 * (v - points[-1].value)
                    if abs(step) < min_step:
                        return points
                    v = points[-1].value + step
            points.append(point)
    return points


def _bisect(make_map, a: BranchPoint, b: BranchPoint, on_a_side, tol: float, **kw):
    """Bisect the parameter between branch points a and b (orbits continued by shooting
    from the a side) until the bracket is below ``tol``; ``on_a_side(point)`` says which
    half a midpoint belongs to.  Returns the final (lo, hi) bracket points."""
    lo, hi = a, b
    while abs(hi.value - lo.value) > tol:
        mid = 0.5 * (lo.value + hi.value)
        try:
            point = shoot_from(make_map, mid, lo.y, a.orbit.periods, **kw)
        except FloquetError:
            break  # Newton fails inside the bracket: report the bracket reached so far
        if on_a_side(point):
            lo = point
        else:
            hi = point
    return lo, hi


def locate(make_map, a: BranchPoint, b: BranchPoint, kind: str, tol: float = 1e-4, **kw):
    """Bisection of the test function ``kind`` between two branch points with opposite signs."""
    side = np.sign(a.orbit.test_functions[kind])
    lo, hi = _bisect(
        make_map, a, b, lambda p: np.sign(p.orbit.test_functions[kind]) == side, tol, **kw
    )
    best = lo if abs(lo.orbit.test_functions[kind]) < abs(hi.orbit.test_functions[kind]) else hi
    return Bifurcation(
        kind, 0.5 * (lo.value + hi.value), best.orbit.multipliers, a.orbit.periods, best
    )


def detect(make_map, branch: list, kinds=("PD", "NS", "fold"), tol: float = 1e-4, **kw):
    """Bifurcations along a computed branch: sign changes of the test functions, located.

    A sign change of the Neimark-Sacker function is kept only if the located critical
    multipliers are a complex pair on the unit circle (not a real pair with product 1).
    """
    found = []
    for a, b in zip(branch[:-1], branch[1:], strict=True):
        ta, tb = a.orbit.test_functions, b.orbit.test_functions
        for kind in kinds:
            if np.sign(ta[kind]) != np.sign(tb[kind]):
                bif = locate(make_map, a, b, kind, tol, **kw)
                if kind == "NS" and critical_kind(bif.multipliers) != "NS":
                    continue
                found.append(bif)
    return found


def _spectral_excess(point: BranchPoint) -> float:
    return float(np.max(np.abs(point.orbit.multipliers)) - 1.0)


def first_instability(make_map, branch: list, tol: float = 1e-4, **kw):
    """Where a stable branch first loses stability, located by bisection on max|mu| - 1.

    Unlike the sign of a test function this cannot miss two crossings inside one step
    of the same kind.  The kind ('PD', 'fold' or 'NS') is read off the critical
    multiplier at the located point.  Returns None if the branch stays stable (or starts
    unstable).
    """
    if not branch or _spectral_excess(branch[0]) >= 0:
        return None
    for a, b in zip(branch[:-1], branch[1:], strict=True):
        if _spectral_excess(b) < 0:
            continue
        lo, hi = _bisect(make_map, a, b, lambda p: _spectral_excess(p) < 0, tol, **kw)
        mu = hi.orbit.multipliers
        crit = mu[int(np.argmax(np.abs(mu)))]
        if abs(crit.imag) > 1e-6:
            kind = "NS"
        else:
            kind = "PD" if crit.real < 0 else "fold"
        return Bifurcation(kind, 0.5 * (lo.value + hi.value), mu, a.orbit.periods, hi)
    return None


def switch_to_doubled(make_map, bif: Bifurcation, value: float, amplitude: float = 1e-2, **kw):
    """Start the period-2k branch born at a period doubling: Newton for F^{2k} at ``value``
    (just past the bifurcation) from the orbit displaced along the multiplier -1
    eigenvector; tries both signs and rejects a return to the period-k orbit."""
    at = make_map(bif.point.value)
    mu, vec = np.linalg.eig(bif.point.orbit.monodromy)
    v = np.real(vec[:, int(np.argmin(np.abs(mu + 1.0)))])
    v /= np.max(np.abs(v))
    pmap = make_map(value)
    for amp in (amplitude, 3 * amplitude, 0.3 * amplitude):
        for sign in (1.0, -1.0):
            y = at.expand(bif.point.orbit.z + sign * amp * v)[0]
            try:
                point = shoot_from(make_map, value, y, 2 * bif.periods, **kw)
            except FloquetError:
                continue
            half = pmap(point.orbit.z, bif.periods)[0]
            if np.max(np.abs(half - point.orbit.z)) > 1e-5:  # genuinely period 2k
                return point
    raise FloquetError("no period-doubled orbit found next to the period doubling")


# --------------------------------------------------------------------------- the PRHTS


def prhts_map_factory(
    base: SystemParams,
    name: str,
    steps_per_period: int = REFERENCE_STEPS,
    y0=None,
):
    """``make_map(value)``: the PRHTS period map with parameter ``name`` = value."""

    def make_map(value: float) -> PRHTSMap:
        return PRHTSMap(base.replace(**{name: value}), steps_per_period, y0)

    return make_map


def attractor_state(
    params: SystemParams, transient: int = 1500, steps_per_period: int = REFERENCE_STEPS
):
    """Full state at t = k T_m after a transient from the operating point (a Newton start)."""
    from ..monolithic import simulate

    tr = simulate(
        params,
        periods=transient,
        steps_per_period=steps_per_period,
        record_every=transient * steps_per_period,
    )
    return tr.y_final


# attracting_orbit: the state must lie this close to the orbit (scaled reduced coordinates:
# mesh deflections in backlashes), where the linearisation that decides stability holds
NEAR_ORBIT = 0.05


def attracting_orbit(
    params: SystemParams,
    y: np.ndarray,
    period: int,
    steps_per_period: int = REFERENCE_STEPS,
    near: float = NEAR_ORBIT,
) -> Orbit | None:
    """The stable periodic orbit that a section state ``y`` is converging to, found by
    Newton shooting at the periods that divide ``period`` (smallest first), or None.

    Near a bifurcation the last orbit before it attracts at a rate |mu|^n with |mu| close
    to 1: a section 5e-6 below the P1 period doubling still alternates after 7500 periods
    and reads as P2 that has not settled.  The orbit and its multipliers decide what a
    longer transient would only approach: a converged orbit with every |mu| < 1 and the
    state within ``near`` of it (scaled: backlashes) is the attractor, of minimal period
    (no proper divisor closes it).
    """
    pmap = PRHTSMap(params, steps_per_period, y_template=y)
    z = pmap.reduce(y)
    for n in (d for d in range(1, period + 1) if period % d == 0):
        try:
            orbit = shoot(pmap, z, n, max_iter=12)
            if not (orbit.stable and np.max(np.abs(z - orbit.z)) <= near):
                continue
            if any(
                np.max(np.abs(pmap(orbit.z, d)[0] - orbit.z)) <= 1e-6
                for d in range(1, n)
                if n % d == 0
            ):
                continue  # a shorter period closes it: found (or refused) there
            return orbit
        except (FloquetError, np.linalg.LinAlgError):
            continue
    return None
