"""ServoPlant FMU: the servo drivetrain of ``servo_energy.drive`` behind FMI 2.0.

Parameters mirror the plant-record keys (``motor.inertia``, ``friction.coulomb``,
...) plus the drive and DC-bus settings; inputs ``q_ref``, ``v_ref``, ``a_ref``;
outputs positions, currents, powers and every energy-balance term.  SI units.
"""

from pythonfmu import Fmi2Slave

from servo_energy.drive.drivetrain import Drivetrain, DrivetrainParameters
from servo_energy.errors import InputError
from servo_energy.fmi import slave as fmu
from servo_energy.fmi.interfaces import PLANT


class ServoPlant(Fmi2Slave):
    author = "servo_energy"
    description = "Servo axis: PM motor, belt/gear, friction, brake motor, shared DC bus, cascaded drive (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        fmu.register(self, PLANT, self.values)
        self.values["transmission.kind"] = fmu.coordinate(self) or "belt"
        self.model = None

    def exit_initialization_mode(self):
        try:
            kind, values = fmu.plant_values(self.values)
            fmu.check_coordinate(self, kind)
            self.model = Drivetrain(DrivetrainParameters(kind, values))
        except InputError as error:
            fmu.fail(self, error)
        self.model.start(self.values["q_ref"], self.values["v_ref"], self.values["a_ref"])
        self.values.update(self.model.outputs())

    def do_step(self, current_time, step_size):
        v = self.values
        self.model.step(step_size, v["q_ref"], v["v_ref"], v["a_ref"])
        v.update(self.model.outputs())
        return True

    def _get_fmu_state(self):
        return fmu.get_state(super()._get_fmu_state(), self.model and self.model.snapshot())

    def _set_fmu_state(self, state):
        variables, hidden = fmu.set_state(state)
        self.values.update(variables)
        if hidden is not None:
            self.model.restore(hidden)
            self.values.update(self.model.outputs())
