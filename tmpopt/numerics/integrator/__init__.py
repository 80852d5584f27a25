"""The event-detecting DOP853 integrator of the jump simulator.

* :mod:`~tmpopt.numerics.integrator.steps`: what both loops share (step control constants,
  :class:`Step`, :class:`EventSpec`, :class:`Path`, the location and recording of events);
* :mod:`~tmpopt.numerics.integrator.dop853`: one DOP853 step as a compiled CasADi function,
  and Hairer's first step;
* :mod:`~tmpopt.numerics.integrator.loop`: :func:`integrate`, the loop in Python;
* :mod:`~tmpopt.numerics.integrator.compiled_loop`: the same loop as compiled batches of
  step attempts (:class:`Batch`);
* :mod:`~tmpopt.numerics.integrator.step_expressions`: the step control and the Illinois
  pass as CasADi expressions, for the compiled loops;
* :mod:`~tmpopt.numerics.integrator.dense_output`: states between the accepted points;
* :mod:`~tmpopt.numerics.integrator.dop853_tableau`: the method's coefficients.
"""

from tmpopt.numerics.integrator.compiled_loop import Batch, batch_stepper
from tmpopt.numerics.integrator.dop853 import (
    dop853_error,
    dop853_stages,
    dop853_stepper,
    initial_step,
)
from tmpopt.numerics.integrator.loop import integrate
from tmpopt.numerics.integrator.steps import (
    EventSpec,
    Path,
    Step,
    crossed_symbolic,
    locate_event,
    record_events,
    step_kinks,
    sx_function,
)

__all__ = [
    "Batch",
    "EventSpec",
    "Path",
    "Step",
    "batch_stepper",
    "crossed_symbolic",
    "dop853_error",
    "dop853_stages",
    "dop853_stepper",
    "initial_step",
    "integrate",
    "locate_event",
    "record_events",
    "step_kinks",
    "sx_function",
]
