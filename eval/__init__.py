"""Evaluation: metrics (numpy), the runner that joins vad + safety + metrics, reports and plots.

Import as `from eval import ...`: the name shadows Python's builtin `eval` otherwise.
"""
