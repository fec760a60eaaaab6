"""The units this project uses, as FMI/SSP unit definitions."""

# unit name -> SI base-unit exponents (FMI 2.0 <BaseUnit> attributes)
BASE_UNITS = {
    "1": {},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m3/s": {"m": 3, "s": -1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/s": {"kg": 1, "m": 2, "s": -3},
    "rad/s2": {"rad": 1, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
}
