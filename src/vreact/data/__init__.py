"""The throw dataset: the canonical throw table (:mod:`vreact.task.table`), recorded
trajectories with ego frames (:mod:`vreact.data.generate`, HDF5 shards laid out by
:mod:`vreact.data.shards`), the behavior policies that fly them (:mod:`vreact.data.policy`),
a PyTorch dataset of 3-frame windows (:mod:`vreact.data.dataset`) and statistics
(:mod:`vreact.data.stats`)."""
