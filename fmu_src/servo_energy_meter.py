"""EnergyMeter FMU: net, consumed (the paper's Eq. 11) and regenerated energy of a power signal.

Integrates ``power_in`` (``use_power``) or ``voltage * current`` over each
communication step; instantiate one per measuring point.  SI units.
"""

from pythonfmu import Fmi2Slave

from servo_energy.fmi import slave as fmu
from servo_energy.fmi.interfaces import METER
from servo_energy.meter import EnergyMeter as Meter


class EnergyMeter(Fmi2Slave):
    author = "servo_energy"
    description = "Energy meter: int P dt, int max(P, 0) dt (Eq. 11), int max(-P, 0) dt (SI)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        fmu.register(self, METER, self.values)
        self.meter = Meter()

    def do_step(self, current_time, step_size):
        v = self.values
        v["power"] = v["power_in"] if v["use_power"] else v["voltage"] * v["current"]
        self.meter.add(v["power"], step_size)
        v["energy"] = self.meter.energy
        v["energy_consumed"] = self.meter.energy_consumed
        v["energy_regenerated"] = self.meter.energy_regenerated
        return True

    def _get_fmu_state(self):
        return fmu.get_state(super()._get_fmu_state(), vars(self.meter))

    def _set_fmu_state(self, state):
        variables, hidden = fmu.set_state(state)
        self.values.update(variables)
        self.meter = Meter(**hidden)
