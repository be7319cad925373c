"""The paper's result figures (3, 7, 8, 9, 10, 11, 12, 13, 14), reproduced: ``nhfmu figures``.

One module per figure or theme, each a ``base.Figure`` (its tasks, pure computations mapped over a
dask cluster, and its rendering); ``registry.FIGURES`` lists them, ``gallery.run_figures`` makes
them, ``draw`` draws the column. This layer sits on top: it uses the analysis, the linear layer
and the scenarios' co-simulations, and nothing below imports it.
"""
