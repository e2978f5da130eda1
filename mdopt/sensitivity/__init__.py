"""``mdopt sensitivity RUN_DIR``: how fragile is a run's optimum, and which domain buys it.

``source`` reopens a finished run (its config, space and best candidate); ``trials``
evaluates a fixed list of points on the run's executor, appending each outcome to a CSV so
an interrupted study resumes; ``gaussian`` is the paper's noise study around the optimum;
``indices`` is SALib's global analysis over the box; ``figures`` draws both; ``command``
is the command line.
"""
