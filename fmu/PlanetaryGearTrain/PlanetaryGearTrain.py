"""PlanetaryGearTrain FMU: carrier, ring, sun and N planets with time-varying mesh
stiffness, mesh damping, transmission error and backlash, plus the governed engine on
the input side and the vehicle load on the ring.

Inputs are the torques of the pump shaft on the sun and of the turbine shaft on the
input shaft; outputs are the speeds those shafts need, and the mesh response.
"""

import math

from pythonfmu import DefaultExperiment

from fmu.runtime.slave import ModelSlave
from prhts import fmu_ode
from prhts import gear_train as gt
from prhts.operating_point import solve_operating_point
from prhts.parameters import GearTrainParams, SystemParams


class PlanetaryGearTrain(ModelSlave):
    params_class = GearTrainParams
    ode_model = fmu_ode.GEAR_TRAIN  # derivatives and port powers: fmu_ode.augmented
    port_names = ("sun", "input")
    description = (
        "PRHTS planetary gear train (purely torsional, Lin & Parker) with engine and vehicle load"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        op = solve_operating_point(SystemParams())
        self.p = None
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=0.006, step_size=1.5e-5
        )
        self.add_start(
            "omega_carrier_start",
            op.omega_carrier,
            "rad/s",
            "carrier (input shaft) speed at the start; default: operating point",
            minimum=0.0,
        )
        self.add_start(
            "omega_ring_start",
            op.omega_ring,
            "rad/s",
            "ring (output) speed at the start; default: operating point",
            minimum=0.0,
        )
        self.add_start(
            "tau_sun_start",
            op.tau_sun,
            "N.m",
            "pump-shaft torque on the sun that the start state carries (static mesh "
            "deflection); default: operating point.  The inputs at initialization do not "
            "enter the start state",
        )
        self.add_input("tau_sun", op.tau_sun, "N.m", "torque applied to the sun by the pump shaft")
        self.add_input(
            "tau_input",
            op.tau_input,
            "N.m",
            "torque applied to the input shaft (carrier) by the turbine shaft",
        )
        # every output comes from fmu_ode.outputs (one evaluation per fmi2GetReal)
        self.add_output("omega_carrier", "rad/s", "carrier and input-shaft speed")
        self.add_output("omega_ring", "rad/s", "ring (output) speed")
        self.add_output("omega_sun", "rad/s", "sun speed (drives the pump shaft)")
        self.add_output("omega_planet", "rad/s", "planet 1 absolute speed about its own axis")
        self.add_output("omega_engine", "rad/s", "engine flywheel speed")
        self.add_output(
            "x", "1", "dimensionless displacement x = delta_s1 / b of the sun-planet-1 mesh"
        )
        self.add_output("x_dot", "1", "dx/dtau, tau = omega_n t")
        self.add_output("F_sun_1", "N", "sun-planet-1 mesh force")
        self.add_output("F_ring_1", "N", "ring-planet-1 mesh force")
        self.add_output("F_sun_total", "N", "sum of the sun-planet mesh forces")
        self.add_output("F_ring_total", "N", "sum of the ring-planet mesh forces")
        self.add_output(
            "load_sharing", "1", "largest sun-planet mesh force over the mean (1 = equal sharing)"
        )
        self.add_output("torque_engine", "N.m", "engine governor torque")
        self.add_output("torque_load", "N.m", "vehicle load torque on the ring")
        self.add_output(
            "energy", "J", "kinetic and strain energy stored in the gear train and engine"
        )
        self.add_output(
            "work_sun",
            "J",
            "work done on the gear train by the pump shaft since the start (sun/pump bond)",
        )
        self.add_output(
            "work_input",
            "J",
            "work done on the gear train by the turbine shaft since the start (input-shaft/turbine bond)",
        )
        self.add_calculated(
            "omega_n",
            lambda: self.p[gt.OMEGA_N],
            "rad/s",
            "mesh natural frequency omega_n = sqrt(k_sp / m_e)",
        )
        self.add_calculated(
            "mesh_period",
            lambda: 2.0 * math.pi / self.p[gt.OMEGA_M],
            "s",
            "mesh period 2 pi / (Omega omega_n): the Poincare-section interval",
        )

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
