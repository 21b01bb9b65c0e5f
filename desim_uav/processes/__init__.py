"""The SimPy processes of one run: event chains, device traffic, UAV flights and recharging trips, the controller.

:mod:`desim_uav.simulation` assembles them; each is built on the pure equations of :mod:`desim_uav.model`.
"""
