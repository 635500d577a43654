"""The built-in scenario presets without a fault, one module each
(:data:`~mbcdr_pin.variants.SCENARIOS`; a fault's scenario is declared beside the fault,
in :mod:`mbcdr_pin.sim.fault_kinds`). They import nothing heavy."""
