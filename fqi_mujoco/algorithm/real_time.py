"""The real-time mode of the control loop: the plant does not wait for the controller.

On a robot, a controller whose computation overruns its control period leaves the
previous command applied while the plant moves on. `closed_loop.run_steps` with a
`RealTime` does the same in simulation: it times each call of the controller on `clock`;
a call that takes longer than the period has overrun ceil(elapsed / period) - 1 whole
periods, during which the previous action stays applied (the first call's "previous" is
zero, clipped to the actuators' range); its action, computed from the state it was given,
is applied after them. Each such call is a missed deadline. A call within its period is
applied at once, as in the ordinary loop, which idealises a controller's latency below
one period as none.
"""

from collections.abc import Callable
import dataclasses
import math
import time

__all__ = ["RealTime", "periods_overrun"]


@dataclasses.dataclass(frozen=True)
class RealTime:
  """The real-time mode's clock.

  Attributes:
    clock: seconds, monotonic (a fake one in tests).
  """

  clock: Callable[[], float] = time.perf_counter


def periods_overrun(elapsed: float, period: float) -> int:
  """The whole control periods a computation of `elapsed` seconds missed: 0 within one
  period, 1 up to two, and so on."""
  if elapsed <= period:
    return 0
  return math.ceil(elapsed / period - 1e-12) - 1
