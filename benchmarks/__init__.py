"""Benchmark scripts (run as ``python benchmarks/NAME.py``): the top layer beside the command line, importing the
library packages and never the command line's internals (an import-linter contract in ``setup.cfg``)."""
