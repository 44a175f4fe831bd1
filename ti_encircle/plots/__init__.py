"""Every figure of the package, one module per kind of output; matplotlib is imported inside the
functions that draw (importing a module here never loads it).

- :mod:`~ti_encircle.plots.style` -- the house style, colours, ticks, file formats and the
  ``--format``/``--dpi`` options;
- :mod:`~ti_encircle.plots.run` -- a run's figures (the paper's Figures 2-4, formation errors)
  and :func:`~ti_encircle.plots.run.save_figures`;
- :mod:`~ti_encircle.plots.scale` -- snapshots and density of large swarms;
- :mod:`~ti_encircle.plots.ensemble` -- an ensemble's spread over its members;
- :mod:`~ti_encircle.plots.sweep` -- ``ti-encircle sweep``'s figures from its rows;
- :mod:`~ti_encircle.plots.compare` -- ``ti-encircle compare``'s observer errors and settling bars.
"""
