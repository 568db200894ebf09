"""Evaluation: scoring a run's predictions into typed records (:mod:`.evaluate`), rendering them
(:mod:`.render`, :mod:`.report`), plots, predictions.csv, the learning curve and part calibration.
The metrics themselves live at the bottom (:mod:`gripforce.metrics`)."""
