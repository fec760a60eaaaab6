"""Static characteristic of the torque converter: torque ratio, efficiency and capacity
against speed ratio, with the stator on its one-way clutch."""

from dataclasses import dataclass

import numpy as np

from . import torque_converter as tc
from .parameters import TorqueConverterParams


@dataclass
class Characteristic:
    speed_ratio: np.ndarray
    torque_ratio: np.ndarray
    efficiency: np.ndarray
    pump_torque: np.ndarray  # N m at the pump speed the curve was taken at
    stator_torque: np.ndarray
    flow: np.ndarray
    pump_speed: float
    coupling_point: float  # speed ratio where the held stator's reaction vanishes (TR = 1)

    @property
    def stall_torque_ratio(self) -> float:
        return float(self.torque_ratio[0])

    @property
    def peak_efficiency(self) -> tuple:
        """(efficiency, speed ratio) at the efficiency maximum of the converter range."""
        mask = self.speed_ratio <= self.coupling_point
        i = int(np.argmax(np.where(mask, self.efficiency, -1.0)))
        return float(self.efficiency[i]), float(self.speed_ratio[i])


def static_characteristic(
    params: TorqueConverterParams | None = None,
    pump_speed: float = 420.0,
    speed_ratios: np.ndarray | None = None,
) -> Characteristic:
    """Steady-state torques over speed ratio at a fixed pump speed (rad/s)."""
    p = (params or TorqueConverterParams()).pack()
    sr = np.linspace(0.0, 0.98, 99) if speed_ratios is None else np.asarray(speed_ratios)
    rows = np.array([tc.static_characteristic(pump_speed, s * pump_speed, p) for s in sr])
    t_p, t_t, t_st, q = rows.T
    tr = -t_t / t_p
    return Characteristic(sr, tr, tr * sr, t_p, t_st, q, pump_speed, _coupling_point(p, pump_speed))


def _coupling_point(p, pump_speed: float) -> float:
    """Bisection on the held stator's reaction torque, which changes sign there."""

    def reaction(sr):
        q = tc.steady_flow(pump_speed, sr * pump_speed, p)
        return -tc.hydraulic_terms(pump_speed, sr * pump_speed, 0.0, q, p)[2]

    lo, hi = 0.0, 0.999
    if reaction(hi) > 0.0:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reaction(mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)
