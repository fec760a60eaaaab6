"""PlanetaryGearTrain FMU: carrier, ring, sun and N planets with time-varying mesh
stiffness, mesh damping, transmission error and backlash, plus the governed engine on
the input side and the vehicle load on the ring.

Inputs are the torques of the pump shaft on the sun and of the turbine shaft on the
input shaft; outputs are the speeds those shafts need, and the mesh response.  Its
variables are declared in fmu/runtime/spec.py.
"""

from fmu.runtime.slave import ModelSlave
from fmu.runtime.spec import model_spec
from prhts import gear_train as gt


class PlanetaryGearTrain(ModelSlave):
    spec = model_spec("PlanetaryGearTrain")

    def initialize(self, params):
        if not (self.omega_carrier_start >= 0 and self.omega_ring_start >= 0):
            raise ValueError(
                "omega_carrier_start and omega_ring_start must be finite and >= 0 "
                f"(got {self.omega_carrier_start}, {self.omega_ring_start})"
            )
        self.p = params.pack(self.omega_carrier_start, self.omega_ring_start)
        # the start state comes from the parameters alone, not from the inputs present at
        # fmi2ExitInitializationMode (hosts that zero every connector would kick it)
        self.y = gt.static_state(self.p, self.tau_sun_start)
