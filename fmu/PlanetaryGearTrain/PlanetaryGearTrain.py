"""PlanetaryGearTrain FMU: carrier, ring, sun and N planets with time-varying mesh
stiffness, mesh damping, transmission error and backlash, plus the governed engine on
the input side and the vehicle load on the ring.

Inputs are the torques of the pump shaft on the sun and of the turbine shaft on the
input shaft; outputs are the speeds those shafts need, and the mesh response.  Its
variables are declared in fmu/runtime/spec.py, its start state in
fmu/runtime/equations.py.
"""

from fmu.runtime.slave import ModelSlave
from fmu.runtime.spec import model_spec


class PlanetaryGearTrain(ModelSlave):
    spec = model_spec("PlanetaryGearTrain")
