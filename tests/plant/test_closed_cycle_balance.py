"""First law of the closed cycle (IVC -> EVO, emulator/plant/cylinder.py) from the kernel's outputs.

Fuel energy released = work + wall heat + internal energy change:

    Q_fuel = x_burn m_f LHV   (CycleOut.x_burn includes comb_eff: the heat the kernel releases by EVO)
    W      = IMEP V_d         (the kernel's trapezoidal int p dV over IVC..EVO)
    Q_wall = CycleOut.q_wall_j
    dU     = CycleOut.du_j    (m int c_v dT with the kernel's piecewise-constant gamma, c_v = R/(g - 1))

The kernel solves d(p V^g) = (g - 1) V^(g-1) dQ exactly per grid step except for V^(g-1) taken at the step's
mean volume; with the trapezoidal work the residual is second order in the grid step: 1.0e-4 of Q_fuel at
most at the shipped 1 CAD (measured over SOI -20..10, 600..2000 rpm, the paper's IVC states), a quarter of
that at 0.5 CAD. The tolerance is three times the measured worst case; a one per cent error in any term
is several times larger.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from emulator.plant.cylinder import CylinderModel

#: p_ivc Pa, T_ivc K, N rpm, phi, x_O2, m_fuel kg: IVC states near the paper's points (as the kernel tests)
STATES = {
    "case1_op1": (158000.0, 337.0, 1200.0, 0.73, 0.177, 1.36e-4),
    "case2": (211000.0, 340.0, 1200.0, 0.73, 0.177, 1.78e-4),
    "case3_op2": (212000.0, 337.0, 1500.0, 0.94, 0.167, 2.15e-4),
    "case4_op2": (212000.0, 339.0, 1500.0, 0.99, 0.110, 1.47e-4),
}
T_WALL = 450.0
REL_TOL = 3e-4  #: of the fuel energy released, at the shipped 1 CAD grid


def _model(cfg, **combustion) -> CylinderModel:
    return CylinderModel(cfg.geometry, dataclasses.replace(cfg.combustion, **combustion), cfg.injection)


@pytest.fixture(scope="module")
def model(cfg) -> CylinderModel:
    return _model(cfg)


def _terms(model: CylinderModel, name: str, soi: float, n_rpm: float | None = None, fuel: bool = True):
    """(Q_fuel, W, Q_wall, dU) in J of one cycle."""
    p, t, n, phi, x_o2, m_f = STATES[name]
    m_f = m_f if fuel else 0.0
    o = model.cycle(p, t, n if n_rpm is None else n_rpm, phi, x_o2, soi, m_f, T_WALL)
    assert (o.ca50_cad is not None) == fuel
    q_fuel = o.x_burn * m_f * model.c.lhv_J_per_kg
    return q_fuel, o.imep_bar * 1e5 * model.vd, o.q_wall_j, o.du_j


def _residual(terms: tuple[float, float, float, float]) -> float:
    q_fuel, w, q_wall, du = terms
    return q_fuel - (w + q_wall + du)


@pytest.mark.parametrize("name", list(STATES))
@pytest.mark.parametrize("soi", [-15.0, -7.3, -2.0, 3.1, 8.0])
def test_fuel_energy_is_work_plus_wall_heat_plus_internal_energy_change(model, name, soi):
    terms = _terms(model, name, soi)
    q_fuel, w, q_wall, du = terms
    assert q_fuel > 0.0 and w > 0.0 and q_wall > 0.0 and du > 0.0  # every term matters
    assert abs(_residual(terms)) < REL_TOL * q_fuel


@pytest.mark.parametrize("n_rpm", [600.0, 2000.0])
def test_the_balance_holds_across_the_speed_range(model, n_rpm):
    terms = _terms(model, "case2", -5.0, n_rpm)
    assert abs(_residual(terms)) < REL_TOL * terms[0]


def test_motored_cycle_work_wall_heat_and_internal_energy_sum_to_zero(model):
    _, w, q_wall, du = terms = _terms(model, "case2", -5.0, fuel=False)
    assert abs(_residual(terms)) < REL_TOL * (abs(w) + abs(q_wall) + abs(du))
    assert w < 0.0 and q_wall > 0.0 and du < 0.0  # net compression work in, heat to the wall, colder at EVO


def test_the_residual_is_the_grids_second_order_error(cfg):
    """Halving the pressure grid quarters the residual: what is left is discretisation, not a lost term
    (a dropped piece of the heat release would stay, and move with the grid alignment)."""
    res = [_residual(_terms(_model(cfg, grid_cad=g), "case2", -5.0)) for g in (1.0, 0.5, 0.25)]
    ratios = [res[0] / res[1], res[1] / res[2]]
    assert all(3.5 < r < 4.5 for r in ratios), (res, ratios)


def test_the_balance_tells_a_one_per_cent_error_in_any_term(model):
    """The check can fail: 1 % of any term is well outside the tolerance, and so is dU taken from the end
    states with one gamma (the kernel's c_v changes at gamma_switch_cad)."""
    q_fuel, w, q_wall, du = _terms(model, "case2", -5.0)
    for k in range(4):
        perturbed = np.array([q_fuel, w, q_wall, du])
        perturbed[k] *= 1.01
        assert abs(_residual(tuple(perturbed))) > 5.0 * REL_TOL * q_fuel, k
    p, t = STATES["case2"][:2]
    o = model.cycle(*STATES["case2"][:5], -5.0, STATES["case2"][5], T_WALL)
    m_r = p * float(model.V[0]) / t  # m R
    du_one_gamma = m_r * (o.t_evo_k - t) / (model.c.gamma_burned - 1.0)
    assert abs(_residual((q_fuel, w, q_wall, du_one_gamma))) > 10.0 * REL_TOL * q_fuel
