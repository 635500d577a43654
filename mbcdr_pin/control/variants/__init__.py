"""The built-in controllers' declarations, one module each (:data:`~mbcdr_pin.config.
variants.CONTROLLERS`): name, keys, baseline and build. Each module imports only the
registry; the controller's class is imported by its build."""
