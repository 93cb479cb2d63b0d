"""AxisSchedule FMU: one machine axis's moves at their start times, repeated every period, behind FMI 2.0.

Up to ``MAX_AXIS_MOVES`` moves per cycle (``moves`` of them used), each its motion law,
start, duration, signed distance and ramp ratio; the axis rests between them and starts each
cycle at 0 (``servo_energy.machine_motion``).  The plant parameters (the same names as the
ServoPlant's) give the optimal law its shape.  SI units.  No exception leaves it: a refused
parameter or step is logged as fmi2Error and the steps return fmi2Discard.
"""

from pythonfmu import Fmi2Slave

from servo_energy.fmi import slave as fmu
from servo_energy.fmi.enumerations import MOTION_LAW
from servo_energy.fmi.interfaces import AXIS_SCHEDULE


class AxisSchedule(Fmi2Slave):
    author = "the servo_energy developers"
    description = "One machine axis's moves at their start times in a periodic cycle (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        fmu.setup_planner(self, AXIS_SCHEDULE)

    def exit_initialization_mode(self):
        fmu.guard(self, "fmi2ExitInitializationMode", self._plan)

    def do_step(self, current_time, step_size):
        return fmu.guard(self, "fmi2DoStep", fmu.step_references, self, current_time, step_size)

    def _plan(self):
        import numpy

        from servo_energy.bus_cycle import PlacedMove
        from servo_energy.drive.drivetrain import DrivetrainParameters
        from servo_energy.machine_cycle import plan_move
        from servo_energy.machine_motion import AxisMotion

        v = self.values
        kind, values = fmu.plant_values(v)
        fmu.check_coordinate(self, kind)
        axis = DrivetrainParameters(kind, values).axis()
        placed, position = [], 0.0
        with numpy.errstate(all="ignore"):  # an overflow is refused below, by name, not warned about
            for k in range(1, v["moves"] + 1):
                name = f"move{k}"
                law = plan_move(
                    MOTION_LAW.item(f"{name}.profile", v[f"{name}.profile"]),
                    v[f"{name}.distance"],
                    v[f"{name}.T"],
                    v[f"{name}.t1_ratio"],
                    axis,
                )
                direction = 1 if v[f"{name}.distance"] > 0.0 else -1
                placed.append(PlacedMove(law, direction, position, v[f"{name}.start"]))
                position += v[f"{name}.distance"]
        fmu.start_references(self, AxisMotion.of(placed, v["period"], v["cycles"]))
