"""The mathematics of the project (``bioflight.models``): no I/O, no plotting, no simulator.

One sub-package per subsystem (``ocellar``, ``accel``; the flight models will sit beside them),
and the modules more than one subsystem uses: ``motion`` (motion profiles and
attitude kinematics), ``gyro`` (a MEMS rate gyro), ``scene`` (the procedural world and its
ray-cast luminance)."""
