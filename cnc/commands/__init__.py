"""The ``cnc`` sub-commands, one module each (``HELP``, ``add_arguments``, ``run``; see ``cnc.cli``).

A command module imports the pipeline inside ``run``: building the argument parser (``cnc --help``,
``cnc post --help``) imports every command module, and it stays light (no numpy, no scipy).
"""

#: The schedulers (``cnc.plan.schedule.METHODS``), named here without importing the planner.
METHODS = ("exact", "he2023", "du2015", "naive")
