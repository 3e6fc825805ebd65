"""Benchmarks run by ``musclebench bench NAME``; each module has
``run(quick: bool = False) -> dict`` returning JSON-able figures."""
