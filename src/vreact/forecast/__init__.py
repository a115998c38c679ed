"""The forecaster: CNN over the last 3 frames + state MLP -> object state -> NME rollout."""
