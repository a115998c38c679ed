"""Evaluation: ``evaluate`` (run an agent over K throws x R repeats, resumable), ``stats``
(summary math) and ``table`` (the paper-style results table)."""
