"""Runtime controllers: the stateful objects that turn sensor readings into voltages.

The same object runs on the virtual twin and on a real rig: ``reset()``, then
``step(k, readings) -> (voltage, signals)`` each sample.
"""

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.integral import IntegralStateFeedback
from flexlab.control.linear_form import LinearControllerForm, RateEstimatorForm, execute_form
from flexlab.control.observer import HighGainObserver
from flexlab.control.pd import PDTracker
from flexlab.control.state_feedback import OpenLoop, StateFeedback, partial_state_gain

__all__ = ["FilteredDerivative", "HighGainObserver", "IntegralStateFeedback",
           "LinearControllerForm", "OpenLoop", "PDTracker", "RateEstimatorForm",
           "StateFeedback", "execute_form", "partial_state_gain"]
