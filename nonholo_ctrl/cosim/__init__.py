"""Co-simulation components and the fixed-step system that steps them, below both masters: the FMU instances
(FMI 2 and 3), the Python laws and plants and the seeded noise block, each a :class:`~nonholo_ctrl.protocol.Component`
(:mod:`.components`), and :class:`~nonholo_ctrl.cosim.system.System` (:mod:`.system`), which the Python master steps
and the C master (:mod:`nonholo_ctrl.native.master`) plans from; :func:`nonholo_ctrl.fmi.cosimulate` is the front of
both."""
