"""TrajectoryPlanner FMU: the motion cycle of ``servo_energy.cycle`` behind FMI 2.0.

Forward move, dwell, return move, dwell, repeated ``round_trips`` times, with
the timing given or chosen for minimum closed-form energy from the plant
parameters (the same names as the ServoPlant's).  ``profile``, ``timing`` and
``transmission.kind`` are Enumerations.  SI units.  No exception leaves it:
a refused parameter or step is logged as fmi2Error and the steps return
fmi2Discard (``servo_energy.fmi.slave.guard``).
"""

from pythonfmu import Fmi2Slave

from servo_energy.fmi import slave as fmu
from servo_energy.fmi.enumerations import MOTION_LAW, TIMING
from servo_energy.fmi.interfaces import PLANNER


class TrajectoryPlanner(Fmi2Slave):
    author = "the servo_energy developers"
    description = "Minimum-energy point-to-point trajectory planner: round trips with dwell (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        fmu.setup_planner(self, PLANNER)

    def exit_initialization_mode(self):
        fmu.guard(self, "fmi2ExitInitializationMode", self._plan)

    def do_step(self, current_time, step_size):
        return fmu.guard(self, "fmi2DoStep", fmu.step_references, self, current_time, step_size)

    def _plan(self):
        import numpy

        from servo_energy.cycle import CycleSettings, plan_cycle
        from servo_energy.drive.drivetrain import DrivetrainParameters

        v = self.values
        kind, values = fmu.plant_values(v)
        fmu.check_coordinate(self, kind)
        axis = DrivetrainParameters(kind, values).axis()
        settings = CycleSettings(
            profile=MOTION_LAW.item("profile", v["profile"]),
            distance=v["distance"],
            duration=v["T"],
            t1=v["t1"],
            t3=v["t3"],
            timing=TIMING.item("timing", v["timing"]),
            t1_ratio=v["t1_ratio"],
            dwell=v["dwell"],
            round_trips=v["round_trips"],
        )
        with numpy.errstate(all="ignore"):  # an overflow is refused below, by name, not warned about
            cycle = plan_cycle(settings, axis)
        move = cycle.move
        planned = {
            "planned_T": float(move.duration),
            "planned_t1": float(move.t1 or 0.0),
            "planned_t3": float(move.t3 or 0.0),
            "energy_round_trip": float(cycle.energy_round_trip),
            "energy_cycle": float(cycle.energy_round_trip * cycle.round_trips),
        }
        fmu.check_finite(tuple(planned), tuple(planned.values()))
        v.update(planned)
        fmu.start_references(self, cycle)
