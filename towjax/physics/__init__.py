"""Pure force models, one module per component (hull, propeller, rudder, steering, autopilot,
towline). Arrays in, arrays out; every function works under ``jit``, ``vmap`` and ``grad``."""
