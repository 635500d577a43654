r"""The supervisor's monitors, one module each (:data:`~mbcdr_pin.variants.MONITORS`).

A monitor is linear inequalities :math:`y = C z + c \ge 0` on the tick's reading vector
z (:class:`~mbcdr_pin.safety.supervisor.Supervisor` names its blocks: ``T``, ``q``,
``dq``, ``x``, ``r``, ``tau``, ``tau_prev`` (applied), ``q_prev``, ``dq_prev``, ``elc``,
``cmd_prev`` (commanded), ``dq_d``);
the supervisor stacks every monitor's rows, in their ``order``, into one matrix S and
checks them all with one product. A monitor also gives its trip's message and what a trip
says about the cable it names. ``e_stop`` and ``overrun`` are inputs, not rows.
"""
