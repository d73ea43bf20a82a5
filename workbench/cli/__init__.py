"""The ``stressgeo`` command line, above the runner and the sweeps."""
