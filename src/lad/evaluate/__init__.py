"""Evaluation: plots and reports now; metrics, experiments and campaigns arrive with later work."""
