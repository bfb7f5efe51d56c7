"""Evaluation of estimates: references, alignment, accuracy metrics, model replay."""
