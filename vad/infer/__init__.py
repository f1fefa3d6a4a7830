"""Inference: run a checkpoint over records (`predictor.py`) and write the predictions file (`export.py`)."""
