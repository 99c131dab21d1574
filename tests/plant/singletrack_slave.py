"""The test FMU: hilbench's own single-track plant as an FMI 2.0 co-simulation slave.

Built by ``pythonfmu`` inside the test suite (tests/plant/conftest.py), never imported by
pytest itself.  Parameters: the start pose ``x0, y0, psi0, vx0``, the plant step ``dt`` (the
communication step must equal it), and for the failure tests ``fail_at`` (a ``fmi2DoStep``
from that time on logs an error and fails: pythonfmu returns fmi2Discard for ``False``) and
``nan_at`` (``y`` is NaN from then on); negative: never.  The failing step does not raise:
pythonfmu 0.7.0 turns an exception into fmi2Error, but the process then crashes in the garbage
collector later (measured here), so a raising FMU could not be tested in-process.
"""

from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from hilbench.vehicle import VehicleParams, VehiclePlant

_PARAMETERS = ("x0", "y0", "psi0", "vx0", "dt", "fail_at", "nan_at")
_OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "delta", "delta_rate", "ay", "alpha_f", "alpha_r")


class SingleTrack(Fmi2Slave):  # type: ignore[misc]
    author = "hilbench tests"
    description = "hilbench's single-track plant (magic-formula tyres, SBW actuator)"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.x0 = 0.0
        self.y0 = 0.0
        self.psi0 = 0.0
        self.vx0 = 30.0
        self.dt = 0.001
        self.fail_at = -1.0
        self.nan_at = -1.0
        self.delta_cmd = 0.0
        for name in _OUTPUTS:
            setattr(self, name, 0.0)
        self._plant: VehiclePlant | None = None
        for name in _PARAMETERS:
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
            )
        self.register_variable(Real("delta_cmd", causality=Fmi2Causality.input))
        for name in _OUTPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def exit_initialization_mode(self) -> None:
        self._plant = VehiclePlant(VehicleParams(), dt=self.dt, vx_target=self.vx0)
        self._plant.reset(x=self.x0, y=self.y0, psi=self.psi0)
        self._publish()

    def _publish(self) -> None:
        assert self._plant is not None
        s = self._plant.state
        self.x, self.y, self.psi, self.vx, self.vy, self.r = s.x, s.y, s.psi, s.vx, s.vy, s.r
        self.delta, self.delta_rate, self.ay = s.delta, s.delta_rate, s.ay
        self.alpha_f, self.alpha_r = s.alpha_f, s.alpha_r

    def do_step(self, current_time: float, step_size: float) -> bool:
        if 0.0 <= self.fail_at <= current_time:
            # the step fails (fmpy: status fmi2Discard), saying why in the FMU's own log
            self.log(f"wheel-speed sensor lost at t={current_time:.3f} s", Fmi2Status.error)
            return False
        assert self._plant is not None
        self._plant.advance(self.delta_cmd, step_size)
        self._publish()
        if 0.0 <= self.nan_at <= current_time:
            self.y = float("nan")
        return True
