"""EnergyMeter FMU: net, consumed (the paper's Eq. 11) and regenerated energy of several power channels.

One instance meters every channel of ``METER_CHANNELS`` (motor, grid, brake):
each integrates its input ``<channel>_power`` (W, e.g. the plant's step-mean
power) over each communication step into ``<channel>_energy``,
``<channel>_energy_consumed`` and ``<channel>_energy_regenerated`` (J).  Needs
Python only: nothing it imports loads numpy.  A non-finite power or a bad step
is logged as fmi2Error and the step returns fmi2Discard.
"""

from pythonfmu import Fmi2Slave

from servo_energy.fmi import slave as fmu
from servo_energy.fmi.interfaces import METER, METER_CHANNELS
from servo_energy.meter import EnergyMeter as Meter


class EnergyMeter(Fmi2Slave):
    author = "the servo_energy developers"
    description = "Energy meter, per channel: int P dt, int max(P, 0) dt (Eq. 11), int max(-P, 0) dt (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        fmu.register(self, METER, self.values)
        self.failure = None
        self.meters = {channel: Meter() for channel in METER_CHANNELS}
        self.inputs = tuple(f"{channel}_power" for channel in METER_CHANNELS)

    def do_step(self, current_time, step_size):
        return fmu.guard(self, "fmi2DoStep", self._step, step_size)

    def _step(self, step_size):
        fmu.check_step(step_size)
        v = self.values
        powers = [v[name] for name in self.inputs]
        fmu.check_finite(self.inputs, powers)
        for (channel, meter), power in zip(self.meters.items(), powers, strict=True):
            meter.add(power, step_size)
            v[f"{channel}_energy"] = meter.energy
            v[f"{channel}_energy_consumed"] = meter.energy_consumed
            v[f"{channel}_energy_regenerated"] = meter.energy_regenerated

    def _get_fmu_state(self):
        hidden = {channel: vars(meter) for channel, meter in self.meters.items()}
        return fmu.get_state(super()._get_fmu_state(), {"meters": hidden, "failure": self.failure})

    def _set_fmu_state(self, state):
        variables, hidden = fmu.set_state(state)
        self.values.update(variables)
        self.meters = {channel: Meter(**saved) for channel, saved in hidden["meters"].items()}
        self.failure = hidden["failure"]
