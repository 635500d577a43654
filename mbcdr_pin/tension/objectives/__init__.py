r"""The tension objectives, one module each (:data:`~mbcdr_pin.variants.OBJECTIVES`): the
centre :math:`c` of :math:`\min \tfrac12\|T - c\|^2` over the admissible tensions (eq. 22).
The registry's default (``mid_range``) is the one default of
:class:`~mbcdr_pin.tension.solver.TensionSolver`, the cable file and the command line."""
