"""Every plot and every widget panel of the package.

- :mod:`.coverage`: partitions, the cost H, densities, Proposition 1 scatter;
- :mod:`.fleet`: the paper's Figures 1-3 and per-iterate frames of a fleet run;
- :mod:`.mpc`: one robot's closed loop under the tracking MPC, and its tuning panel;
- :mod:`.terminal`: terminal sets of Algorithm 2;
- :mod:`.widgets`: ipywidgets panels for fleet runs.

Plot functions take ``ax=None``, draw on that Axes (a new figure only when it
is None) and return it; nothing calls ``plt.show()`` or changes the backend.
"""
