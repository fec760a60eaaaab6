"""TorqueConverter FMU: Hrovat-Tobler pump, turbine and stator (on a one-way clutch),
the torus flow, and the compliant shafts to the sun (pump) and to the input shaft
(turbine).

Inputs are the speeds of the gear-train ends of the two shafts; outputs are the shaft
reactions on the gear train and the converter's state.  Its variables are declared in
fmu/runtime/spec.py.
"""

from fmu.runtime.slave import ModelSlave
from fmu.runtime.spec import model_spec
from prhts.operating_point import converter_static_state


class TorqueConverter(ModelSlave):
    spec = model_spec("TorqueConverter")

    def initialize(self, params):
        self.p = params.pack()
        try:
            # from the parameters alone, not from the inputs present at exit init
            self.y = converter_static_state(self.p, self.omega_pump_start, self.omega_turbine_start)
        except ValueError as err:
            raise ValueError(f"omega_pump_start / omega_turbine_start: {err}") from None
