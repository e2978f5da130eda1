"""Robust optimisation over scenarios: ``robust.scenarios=K`` and ``mdopt evaluate``.

``settings.py`` owns the ``robust`` table (every default and check); ``fanout.py`` turns each
candidate into K scenario tasks for the executor and their outcomes back into one;
``log.py`` writes ``scenarios.csv``; ``evaluate.py`` is the held-out check of a run's best.
"""
