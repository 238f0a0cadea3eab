.. rubric:: Plant state and sensor readings

What a control loop reads from and sends to a :class:`~cablerobot.simulation.plant.Plant` each cycle
(``examples/own_control_loop.py`` is a complete loop; :func:`~cablerobot.simulation.runner.run_handling`
adds encoder quantisation, force-sensor bias and noise, payload events and faults). All arrays have one
entry per cable, row ``i`` being cable ``i + 1``.

.. list-table::
   :header-rows: 1
   :widths: 28 18 54

   * - name
     - shape, unit
     - meaning
   * - :attr:`Plant.motor_angles <cablerobot.simulation.plant.Plant.motor_angles>`
     - ``(m,)`` rad
     - motor angles: what the encoders read (before quantisation); a view of the state
   * - :attr:`Plant.motor_speeds <cablerobot.simulation.plant.Plant.motor_speeds>`
     - ``(m,)`` rad/s
     - motor speeds; a view of the state
   * - :attr:`Plant.f_winch <cablerobot.simulation.plant.Plant.f_winch>`
     - ``(m,)`` N
     - cable forces at the winch, what the force sensors measure (guidance friction included; the
       logs' ``forces_measured`` adds sensor bias and noise)
   * - :attr:`Plant.f_plat <cablerobot.simulation.plant.Plant.f_plat>`
     - ``(m,)`` N
     - true cable forces at the platform (the logs' ``forces_true``); zero for a slack or cut cable
   * - :attr:`Plant.tau <cablerobot.simulation.plant.Plant.tau>`
     - ``(m,)`` N m
     - motor torques of the drives' velocity loops (the logs' ``motor_torques``)
   * - :meth:`Plant.pose() <cablerobot.simulation.plant.Plant.pose>`
     - ``(6,)`` m, rad
     - true pose ``[x, y, z, alpha, beta, gamma]``; :meth:`~cablerobot.simulation.plant.Plant.rotation`
       its rotation matrix
   * - :attr:`Plant.payload_position <cablerobot.simulation.plant.Plant.payload_position>`
     - ``(3,)`` m
     - position of the hanging payload (zeros if none hangs)
   * - ``Plant.payload_attached``
     - bool
     - the payload is hooked on (:meth:`~cablerobot.simulation.plant.Plant.attach_payload`)
   * - :meth:`Plant.advance(omega_cmd, dt) <cablerobot.simulation.plant.Plant.advance>`
     - ``(m,)`` rad/s in
     - the command: motor speeds held for ``dt`` while the plant integrates (RK4 sub-steps)

``f_winch``, ``f_plat``, ``tau`` are read-only properties over the plant's own buffers, which every
``advance``, ``set_rest``, ``attach_payload`` and ``detach_payload`` updates in place: read them after the
call, and copy them to keep a value (the next call overwrites the array); assigning to them raises
``AttributeError``.
