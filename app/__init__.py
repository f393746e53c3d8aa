"""The operator-facing side: CLI, service, REST API, viewer and benchmarks."""
