"""The rotary flexible joint's tuning problem: the dominant pair of its pole placement.

Workbook 001 designs the joint's gain by placing four poles: a dominant pair from the
damping ratio ``zeta`` and the natural frequency ``wn`` (sec. 3.1: 0.6 and 20 rad/s;
the lab's default 0.75 and 14 rad/s) and two real poles to its left (-30 and -40).
``flexlab tune --lab rotary-flexible-joint`` searches ``(zeta, wn)`` with the extra poles
kept where the configuration puts them (``scale_extra_poles=True`` also searches a common factor on
them), in simulation of the lab's tracking experiment with the lab's own controller
(its velocity estimates included, on the compiled form engine), then confirms the chosen
gain on the twin.

The lab module does not import this one's dependencies: the lab is looked up in the
registry when a problem is made.

Examples
--------
>>> p = tuning_problem()
>>> p.weight_names, p.base_q, p.gain_family.kind
(('zeta', 'wn'), (0.75, 14.0), 'pole placement')
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np

from flexlab.errors import DesignError
from flexlab.labs.registry import load_lab
from flexlab.params.core import ParameterSet

__all__ = ["EXTRA_SCALE_BOUNDS", "TUNING_BOUNDS", "TUNING_SEARCH", "tuning_problem"]

LAB_ID = "rotary-flexible-joint"

#: Search range of ``zeta`` (linear) and ``wn`` (rad/s, log): around the workbook's 0.6
#: and 20 rad/s, from a pair that rings to one as damped as a complex pair gets, and from
#: a loop slower than the settling limit allows to one that needs more than 10 V.
TUNING_BOUNDS = ((0.4, 0.95), (5.0, 40.0))
#: Search range of the common factor on the extra poles (``scale_extra_poles``).
EXTRA_SCALE_BOUNDS = (0.5, 3.0)
#: Global and local rounds: two (or three) parameters need far fewer candidates than the
#: four LQR weights of the link.
TUNING_SEARCH = (256, 128)


def tuning_problem(params: ParameterSet | None = None, *, config=None,
                   zeta: float | None = None, wn: float | None = None,
                   extra_poles: Sequence[float] | None = None,
                   scale_extra_poles: bool = False, sample_time_s: float = 1e-3):
    """The joint's pole-placement tuning problem (for :func:`flexlab.design.tune.tune`).

    Parameters
    ----------
    params : ParameterSet, optional
        The design model's parameters (default: the catalog's).
    config : RotaryFlexibleJointConfig, optional
        The lab's configuration: tracking setup, observers, reference ``zeta``, ``wn``
        and extra poles (default: the lab's).
    zeta, wn, extra_poles : optional
        Replace the configuration's reference pair and extra poles.  The reference pair
        is the tuner's first candidate and the base of a sweep.
    scale_extra_poles : bool
        Also search a common factor on the extra poles (:data:`EXTRA_SCALE_BOUNDS`).
    sample_time_s : float
        The loop's sample time.

    Raises
    ------
    DesignError
        For a configuration with its own four poles (nothing to search) or a bad pair.
    """
    from flexlab.design.tune import TuningProblem
    from flexlab.design.tuning_family import placement_family

    lab = load_lab(LAB_ID)
    config = config or lab.config_type()
    if config.poles is not None:
        raise DesignError("the tuner searches zeta and wn of the dominant pair; this "
                          "configuration gives its four poles instead")
    changes = {k: v for k, v in (("zeta", zeta), ("wn", wn)) if v is not None}
    if extra_poles is not None:
        changes["extra_poles"] = tuple(float(np.real(p)) for p in extra_poles)
    config = dataclasses.replace(config, **changes)
    lab.check_config(config)
    params = params if params is not None else lab.nominal_parameters()
    base: tuple[float, ...] = (float(config.zeta), float(config.wn))
    bounds = TUNING_BOUNDS + ((EXTRA_SCALE_BOUNDS,) if scale_extra_poles else ())
    names = ("zeta", "wn") + (("extra_scale",) if scale_extra_poles else ())
    if scale_extra_poles:
        base += (1.0,)
    # the reference design is always inside the searched box
    bounds = tuple((min(lo, b), max(hi, b)) for (lo, hi), b in zip(bounds, base, strict=True))
    model = lab.linear_model(params)
    # the lab's controller, its estimate (a Kalman filter) made on this design model
    controller = functools.partial(lab.runtime_controller, config=config, model=model)
    law = controller(np.zeros(4), [0.0], sample_time_s=sample_time_s).describe().get(
        "law", "u = K (x_d - x)")
    space = lab.design_space() if lab.design_space is not None else None
    family = space.plant_family(params) if space is not None and space.plant_family else ()
    return TuningProblem(
        lab=lab.id, params=params, model_factory=lab.linear_model,
        setup=config.tracking_setup(), positions=tuple(model.outputs), zero_at_start=(),
        derivative_cutoff_rad_s=tuple(config.observer_cutoff_rad_s),
        sample_time_s=sample_time_s, weight_names=names, bounds=bounds, base_q=base,
        robust_family=tuple(family),
        rig_factory=lambda seed: lab.make_virtual_rig(seed, sample_time_s),
        default_criterion="robust",
        family=placement_family(config.extra_poles, scale_extra=scale_extra_poles),
        controller=controller, search=TUNING_SEARCH, closest="fewest-failing",
        control_law=law)
