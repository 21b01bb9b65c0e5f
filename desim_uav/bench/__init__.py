"""Speed measurements: the main simulator against a deliberately naive SimPy model.

:mod:`desim_uav.bench.naive` is the naive yardstick, :mod:`analysis.bench`
times both (``bench``). Timings are reported, never asserted in tests.
"""
