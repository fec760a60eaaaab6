"""The plain-Python equations (what the FMUs run) and their numba compilation agree."""

import re

import numba
import numpy as np
import pytest

from prhts import gear_train as gt
from prhts import system
from prhts import torque_converter as tc
from prhts.monolithic import prepare, rhs_compiled


@numba.njit
def _gear_rhs(t, y, tau_sun, tau_input, p):
    dy = np.empty_like(y)
    gt.rhs(t, y, tau_sun, tau_input, p, dy)
    return dy


@numba.njit
def _converter_rhs(y, w_p, w_t, p):
    dy = np.empty_like(y)
    t_st = tc.rhs(y, w_p, w_t, p, dy)
    return dy, t_st


def _random_states(seed, count=20):
    rng = np.random.default_rng(seed)
    pg, pc, y0 = prepare()
    ng = system.n_gear_states(pg)
    for _ in range(count):
        y = y0 * (1 + 0.05 * rng.standard_normal(y0.size))
        y[:6] = y0[:6] + 3e-5 * rng.standard_normal(6)  # cross the dead zone either way
        y[ng + tc.N_ST] = rng.choice([0.0, 5.0 * rng.random()])  # locked and free stator
        yield rng.random() * 1e-3, y, pg, pc, ng


@pytest.mark.parametrize("seed", [1, 2])
def test_gear_train_pure_equals_compiled(seed):
    for t, y, pg, _pc, ng in _random_states(seed):
        yg = y[:ng]
        tau_s, tau_i = -250 * (1 + np.random.default_rng(seed).random()), 400.0
        pure = [0.0] * ng
        gt.rhs(t, list(yg), tau_s, tau_i, list(pg), pure)
        np.testing.assert_allclose(pure, _gear_rhs(t, yg, tau_s, tau_i, pg), rtol=1e-13, atol=0)


@pytest.mark.parametrize("seed", [3, 4])
def test_converter_pure_equals_compiled(seed):
    for _t, y, _pg, pc, ng in _random_states(seed):
        yc = y[ng:]
        pure = [0.0] * tc.N_STATES
        t_st = tc.rhs(list(yc), 430.0, 215.0, list(pc), pure)
        dy, t_st_c = _converter_rhs(yc, 430.0, 215.0, pc)
        np.testing.assert_allclose(pure, dy, rtol=1e-13, atol=1e-300)
        assert t_st == pytest.approx(t_st_c, rel=1e-13, abs=1e-300)


def test_system_pure_equals_compiled():
    for t, y, pg, pc, _ng in _random_states(5):
        pure = np.empty_like(y)
        system.rhs(t, y, pg, pc, pure)  # plain Python on NumPy views
        np.testing.assert_allclose(pure, rhs_compiled(t, y, pg, pc), rtol=1e-13, atol=0)


def test_hot_loop_counts_no_references_and_inlines_the_equations():
    """The RK4 hot loop is compiled without reference counting (its cost dominated) and
    with every equation function inlined (numba's calls cost about a sixth of it)."""
    from prhts import monolithic as mono

    for kernel in (mono.advance,):
        assert kernel.targetoptions.get("_nrt") is False, kernel
    pg, pc, y0 = prepare()
    fresh = numba.njit(**{k: v for k, v in mono.HOT.items() if k != "cache"})(mono.advance.py_func)
    out = np.empty((3, system.N_OUTPUTS))
    fresh(y0.copy(), 0.0, 1e-6, 4, 2, pg, pc, mono.work_buffer(y0.size), out[0], out)
    llvm = "".join(fresh.inspect_llvm().values())
    assert "NRT_incref" not in llvm and "NRT_decref" not in llvm
    # mangled names of prhts functions: _ZN5prhts10gear_train..., _ZN5prhts6system...
    called = re.findall(r"call [^\n]*?@\"?(_ZN5prhts\w+)", llvm)
    assert called, "no call found at all: the pattern no longer matches numba's IR"
    hot = ("10gear_train", "16torque_converter", "6system", "10integrator")
    assert not [name for name in called if name[len("_ZN5prhts") :].startswith(hot)], called


def test_compiled_rk4_equals_plain_python_rk4():
    """mono.advance against a plain-Python RK4 of the plain-Python equations, cut at the
    contact changes by the plain-Python ``prhts.contact``: 200 steps of 1e-5 s (about 12
    per mesh period, so that contacts change inside steps and steps are cut)."""
    from prhts import contact
    from prhts import gear_train as gt
    from prhts import monolithic as mono

    pg, pc, y0 = prepare()
    dt = 1e-5
    y = y0.copy()
    out = np.empty((1, system.N_OUTPUTS))
    mono.advance(y, 0.0, dt, 200, 0, pg, pc, mono.work_buffer(y.size), out[0], out)
    yp, pgl, pcl = y0.tolist(), pg.tolist(), pc.tolist()
    n = len(yp)
    meshes = 2 * int(pg[gt.N_PLANETS])

    def rk4(t, yp, h):
        k = [[0.0] * n for _ in range(4)]
        system.rhs(t, yp, pgl, pcl, k[0])
        system.rhs(t + 0.5 * h, [yp[j] + 0.5 * h * k[0][j] for j in range(n)], pgl, pcl, k[1])
        system.rhs(t + 0.5 * h, [yp[j] + 0.5 * h * k[1][j] for j in range(n)], pgl, pcl, k[2])
        system.rhs(t + h, [yp[j] + h * k[2][j] for j in range(n)], pgl, pcl, k[3])
        return [
            yp[j] + h / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]) for j in range(n)
        ]

    def gaps(t, yp):
        d, v = [0.0] * meshes, [0.0] * meshes
        contact.mesh_gaps(*gt.mesh_clock(t, pgl), yp, pgl, d, v)
        return d, v

    cuts = 0
    for i in range(200):
        t, end = i * dt, i * dt + dt
        while True:
            left = dt - (t - i * dt)
            trial = rk4(t, yp, left)
            f = contact.first_crossing(*gaps(t, yp), *gaps(end, trial), left, pgl)
            if f >= 1.0 - contact.MIN_FRACTION:
                yp = trial
                break
            yp = rk4(t, yp, f * left)
            t += f * left
            cuts += 1
    assert cuts > 10  # the comparison covers the cut steps
    np.testing.assert_allclose(y, yp, rtol=1e-12, atol=0)


def test_numba_cache_of_prhts_follows_every_prhts_source():
    """A cached function embeds equations of other files: its stamp covers them all."""
    from prhts import _jit_cache
    from prhts import monolithic as mono

    locator = mono.rhs_compiled._cache._impl.locator
    assert type(locator).__name__.startswith("Prhts"), type(locator)
    assert locator.get_source_stamp()[1] == _jit_cache.sources_digest()
