"""TorqueConverter FMU: Hrovat-Tobler pump, turbine and stator (on a one-way clutch),
the torus flow, and the compliant shafts to the sun (pump) and to the input shaft
(turbine).

Inputs are the speeds of the gear-train ends of the two shafts; outputs are the shaft
reactions on the gear train and the converter's state.  Its variables are declared in
fmu/runtime/spec.py, its start state in fmu/runtime/equations.py.
"""

from fmu.runtime.slave import ModelSlave
from fmu.runtime.spec import model_spec


class TorqueConverter(ModelSlave):
    spec = model_spec("TorqueConverter")
