"""Evaluation: metrics, tables, plots and the report."""
