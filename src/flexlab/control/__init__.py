"""Runtime controllers: the stateful objects that turn sensor readings into voltages."""

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.integral import IntegralStateFeedback
from flexlab.control.linear_form import LinearControllerForm, RateEstimatorForm, execute_form
from flexlab.control.observer import HighGainObserver
from flexlab.control.pd import PDTracker
from flexlab.control.state_feedback import OpenLoop, StateFeedback

__all__ = ["FilteredDerivative", "HighGainObserver", "IntegralStateFeedback",
           "LinearControllerForm", "OpenLoop", "PDTracker", "RateEstimatorForm",
           "StateFeedback", "execute_form"]
