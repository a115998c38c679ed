"""Evaluation: ``evaluate`` (run an agent over K throws x R repeats, resumable), ``forecaster`` (a
forecaster's errors on recorded throws), ``stats``
(summary math) and ``table`` (the paper-style results table)."""
