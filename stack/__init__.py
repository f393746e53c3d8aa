"""Off-road navigation stack: algorithms and the built-in simulator (no web or plotting imports)."""
