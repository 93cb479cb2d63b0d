"""TrajectoryPlanner FMU: the motion cycle of ``servo_energy.cycle`` behind FMI 2.0.

Forward move, dwell, return move, dwell, repeated ``round_trips`` times, with
the timing given or chosen for minimum closed-form energy from the plant
parameters (the same names as the ServoPlant's).  SI units.
"""

from pythonfmu import Fmi2Slave

from servo_energy.cycle import CycleSampler, CycleSettings, plan_cycle
from servo_energy.drive.drivetrain import DrivetrainParameters
from servo_energy.errors import InputError
from servo_energy.fmi import slave as fmu
from servo_energy.fmi.interfaces import PLANNER


class TrajectoryPlanner(Fmi2Slave):
    author = "servo_energy"
    description = "Minimum-energy point-to-point trajectory planner: round trips with dwell (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        fmu.register(self, PLANNER, self.values)
        self.values["transmission.kind"] = fmu.coordinate(self) or "belt"
        self.cycle = None
        self.sampler = None

    def exit_initialization_mode(self):
        v = self.values
        try:
            kind, values = fmu.plant_values(v)
            fmu.check_coordinate(self, kind)
            axis = DrivetrainParameters(kind, values).axis()
            settings = CycleSettings(
                profile=v["profile"],
                distance=v["distance"],
                duration=v["T"],
                t1=v["t1"],
                t3=v["t3"],
                timing=v["timing"],
                t1_ratio=v["t1_ratio"],
                dwell=v["dwell"],
                round_trips=v["round_trips"],
            )
            self.cycle = plan_cycle(settings, axis)
        except InputError as error:
            fmu.fail(self, error)
        move = self.cycle.move
        v["planned_T"] = float(move.duration)
        v["planned_t1"] = float(move.t1 or 0.0)
        v["planned_t3"] = float(move.t3 or 0.0)
        v["energy_round_trip"] = self.cycle.energy_round_trip
        v["energy_cycle"] = self.cycle.energy_round_trip * self.cycle.round_trips
        self.sampler = CycleSampler(self.cycle)
        v["q_ref"], v["v_ref"], v["a_ref"], v["finished"] = self.cycle.at_time(0.0)

    def do_step(self, current_time, step_size):
        v = self.values
        references = self.sampler.sample(current_time + step_size, step_size)
        v["q_ref"], v["v_ref"], v["a_ref"], v["finished"] = references
        return True
