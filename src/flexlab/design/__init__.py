"""Controller design: LQR, Bryson's rule, pole placement, integral action (LQI), tuning.

Each method takes a :class:`~flexlab.linear.LinearModel` and keyword-only options and
returns a frozen result with named fields and ``to_dict()``.

Examples
--------
>>> import numpy as np
>>> from flexlab.design import lqr
>>> from flexlab.labs.rotary_flexible_link import linear_model, nominal_parameters
>>> design = lqr(linear_model(nominal_parameters()), Q=np.diag([400, 700, 3, 0.5]), R=1.0)
>>> design.gain.shape
(4,)
"""

from flexlab.design.batch_lqr import BatchLQR, batch_lqr
from flexlab.design.bryson import BrysonWeights, bryson_weights, parse_maxima
from flexlab.design.lqi import LQIDesign, augment, lqi
from flexlab.design.lqr import LQRDesign, diagonal_weights, lqr
from flexlab.design.place import PolePlacement, desired_poles, dominant_poles, place

__all__ = ["BatchLQR", "BrysonWeights", "LQIDesign", "LQRDesign", "PolePlacement", "augment",
           "batch_lqr", "bryson_weights", "desired_poles", "diagonal_weights",
           "dominant_poles", "lqi", "lqr", "parse_maxima", "place"]
