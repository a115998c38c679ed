"""The model-free baseline's policy package (network + loading); see :mod:`.policy`."""
