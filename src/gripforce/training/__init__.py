"""Training: SAM, the trainer, cross-validation, hyperband search."""
