"""Pure control laws: no I/O, no clock, no globals (see :mod:`px4_smc.control.base`)."""
