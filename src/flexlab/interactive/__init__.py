"""The live tuning page of a lab (``flexlab studio``) and its state.

* :mod:`flexlab.interactive.session` -- :class:`TuningSession`: design, simulation,
  uncertainty band, rig runs and the tuning log, without a page (numpy only);
* :mod:`flexlab.interactive.view` -- what the page draws, as plain data: plot columns,
  specification lines, the spec table;
* :mod:`flexlab.interactive.page` -- the page itself (Panel, extra ``studio``): one
  object that works in a browser tab and in Jupyter (:func:`flexlab.studio`);
* :mod:`flexlab.interactive.server` -- serving the page on a local port.
"""
