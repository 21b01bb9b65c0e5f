"""The ``desim-uav`` command line: the application layer (it may import every package)."""
