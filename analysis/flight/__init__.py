"""Flight dynamics and control (dissertation ch. 4): studies, checks and figures.

* ``roll`` -- the 1-DOF roll loop of ch. 4.2.2.1, its two routes and its checks;
* ``plots`` -- its figures.
"""
