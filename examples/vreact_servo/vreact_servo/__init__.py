"""A visual-servoing agent for vreact, from outside the project (docs/benchmark.md)."""
