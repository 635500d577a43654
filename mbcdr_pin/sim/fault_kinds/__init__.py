"""The built-in faults, one module each (:data:`~mbcdr_pin.variants.FAULTS`): the fault's
keys, where it is injected, the monitors that should see it, and its scenario
(``mbcdr run --scenario NAME``). They import nothing heavy."""
