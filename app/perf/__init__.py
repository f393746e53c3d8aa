"""Benchmarks behind `offroad-nav perf NAME`; each module is one benchmark (see app.commands.perf)."""
