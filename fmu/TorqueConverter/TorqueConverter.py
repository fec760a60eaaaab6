"""TorqueConverter FMU: Hrovat-Tobler pump, turbine and stator (on a one-way clutch),
the torus flow, and the compliant shafts to the sun (pump) and to the input shaft
(turbine).

Inputs are the speeds of the gear-train ends of the two shafts; outputs are the shaft
reactions on the gear train and the converter's state.
"""

from pythonfmu import DefaultExperiment

from fmu.runtime.slave import ModelSlave
from prhts import fmu_ode
from prhts.operating_point import converter_static_state, solve_operating_point
from prhts.parameters import SystemParams, TorqueConverterParams


class TorqueConverter(ModelSlave):
    params_class = TorqueConverterParams
    ode_model = fmu_ode.TORQUE_CONVERTER  # derivatives and port powers: fmu_ode.augmented
    port_names = ("pump", "turbine")
    description = "PRHTS torque converter (Hrovat & Tobler) with compliant pump and turbine shafts"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        op = solve_operating_point(SystemParams())
        self.p = None
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=0.006, step_size=1.5e-5
        )
        self.add_input(
            "omega_pump",
            op.omega_sun,
            "rad/s",
            "speed of the gear-train end of the pump shaft (the sun)",
        )
        self.add_input(
            "omega_turbine",
            op.omega_carrier,
            "rad/s",
            "speed of the gear-train end of the turbine shaft (the input shaft)",
        )
        self.add_start(
            "omega_pump_start",
            op.omega_sun,
            "rad/s",
            "pump-shaft (sun) speed of the start state; default: operating point.  The "
            "inputs at initialization do not enter the start state",
            minimum=0.0,
        )
        self.add_start(
            "omega_turbine_start",
            op.omega_carrier,
            "rad/s",
            "turbine-shaft (input shaft) speed of the start state; default: operating point",
            minimum=0.0,
        )
        # every output comes from fmu_ode.outputs (one evaluation per fmi2GetReal)
        self.add_output(
            "tau_pump",
            "N.m",
            "torque the pump shaft applies to the sun (= minus the torque driving the pump)",
            depends_on=("omega_pump",),  # through the shaft damping
        )
        self.add_output(
            "tau_turbine",
            "N.m",
            "torque the turbine shaft applies to the input shaft",
            depends_on=("omega_turbine",),
        )
        self.add_output("omega_pump_impeller", "rad/s", "pump impeller speed n_p")
        self.add_output("omega_turbine_impeller", "rad/s", "turbine speed n_t")
        self.add_output(
            "omega_stator", "rad/s", "stator speed n_st (0 while the one-way clutch holds)"
        )
        self.add_output("Q", "m3/s", "torus volume flow")
        self.add_output("speed_ratio", "1", "turbine over pump speed")
        self.add_output("torque_ratio", "1", "turbine over pump hydrodynamic torque, -h_t / h_p")
        self.add_output(
            "torque_stator",
            "N.m",
            "torque from the housing on the stator (one-way clutch reaction)",
            depends_on=("omega_pump", "omega_turbine"),
        )
        self.add_output(
            "work_pump",
            "J",
            "work done on the converter through the pump shaft since the start (sun/pump bond)",
        )
        self.add_output(
            "work_turbine",
            "J",
            "work done on the converter through the turbine shaft since the start (input-shaft/turbine bond)",
        )
        self.add_output(
            "energy", "J", "kinetic energy of impellers and fluid plus shaft strain energy"
        )

    def initialize(self, params):
        self.p = params.pack()
        try:
            # from the parameters alone, not from the inputs present at exit init
            self.y = converter_static_state(self.p, self.omega_pump_start, self.omega_turbine_start)
        except ValueError as err:
            raise ValueError(f"omega_pump_start / omega_turbine_start: {err}") from None
